//! Bad input never panics: programs with handles out of range, wrong kinds and wrong types in
//! every place the runtime follows are either rejected by `Runtime::new` or run to the end,
//! failing tasks with reasons. A fixed-seed generator keeps the test deterministic.

mod support;

use std::sync::Arc;

use prodc_ir::{Action, Expr, FieldId, Program, SignalId, StateId, TaskId, TaskVarId, Trigger, Value};
use prodc_runtime::{Config, Runtime};
use support::{eye_script, fig6};

struct XorShift(u64);

impl XorShift {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

fn mutate_expr(e: &mut Expr, rng: &mut XorShift) {
    match e {
        Expr::Data(f) => *f = FieldId(rng.below(3) as u32),
        Expr::TaskVar(v) => *v = TaskVarId(rng.below(3) as u32),
        Expr::Const(v) => {
            *v = match rng.below(4) {
                0 => Value::Int(0),
                1 => Value::Bool(true),
                2 => Value::Symbol(prodc_ir::Symbol(rng.below(5) as u32)),
                _ => Value::Vec3([1.0, 2.0, 3.0]),
            }
        }
        _ => {}
    }
}

fn mutate(p: &mut Program, rng: &mut XorShift) {
    let (nt, ns) = (p.tasks.len(), p.signals.len());
    let t = rng.below(nt);
    let task = &mut p.tasks[t];
    match rng.below(9) {
        0 => task.parent = Some(TaskId(rng.below(nt + 1) as u32)),
        1 => task.children.push(TaskId(rng.below(nt + 1) as u32)),
        2 => task.accepts.push(SignalId(rng.below(ns + 1) as u32)),
        3 => task.registers.push(SignalId(rng.below(ns) as u32)),
        4 => task.initial = Some(StateId(rng.below(task.states.len() + 1) as u32)),
        _ => {
            if task.states.is_empty() {
                return;
            }
            let s = rng.below(task.states.len());
            let n_states = task.states.len();
            let state = &mut task.states[s];
            if let Some(tr) = state.transitions.first_mut() {
                match rng.below(3) {
                    0 => tr.target = StateId(rng.below(n_states + 1) as u32),
                    1 => tr.trigger = Trigger::Ack(SignalId(rng.below(ns) as u32)),
                    _ => tr.trigger = Trigger::After(rng.below(50) as u64),
                }
            }
            for a in state.entry.iter_mut().chain(state.transitions.iter_mut().flat_map(|t| &mut t.actions)) {
                match a {
                    Action::Send { signal, to, args } => {
                        *signal = SignalId(rng.below(ns + 1) as u32);
                        *to = TaskId(rng.below(nt + 1) as u32);
                        args.iter_mut().for_each(|(_, e)| mutate_expr(e, rng));
                    }
                    Action::Ack { signal, args } | Action::Post { signal, args } => {
                        *signal = SignalId(rng.below(ns) as u32);
                        args.iter_mut().for_each(|(_, e)| mutate_expr(e, rng));
                    }
                    Action::Set { var, value } => {
                        *var = TaskVarId(rng.below(2) as u32);
                        mutate_expr(value, rng);
                    }
                    _ => {}
                }
            }
        }
    }
}

#[test]
fn mutated_programs_are_rejected_or_run_without_panicking() {
    let base: Program = (*fig6()).clone();
    let mut rng = XorShift(0x9E37_79B9_7F4A_7C15);
    let (mut rejected, mut ran, mut with_failures) = (0, 0, 0);
    for _ in 0..400 {
        let mut p = base.clone();
        for _ in 0..1 + rng.below(4) {
            mutate(&mut p, &mut rng);
        }
        let Ok(mut rt) = Runtime::new(Arc::new(p), Config::default()) else {
            rejected += 1;
            continue;
        };
        rt.bind_hardware("eye", Box::new(eye_script()));
        rt.start().unwrap();
        rt.run_until(300_000).unwrap();
        let _ = prodc_runtime::render_trace(&rt.trace_jsonl(), None);
        ran += 1;
        if rt.tmdb().records().iter().any(|r| r.failure.is_some()) {
            with_failures += 1;
        }
    }
    // The generator must exercise both outcomes, or the test proves nothing.
    assert!(
        rejected > 50 && ran > 50 && with_failures > 20,
        "{rejected} rejected, {ran} ran, {with_failures} failed"
    );
}
