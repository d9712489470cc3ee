//! The pick-and-place decision cycle the `decision` benchmark and the `decision_loop` example run:
//! three rules over a phase and a sensor fact. Approach while far (a host call), switch to grasp
//! when close, lift back to approach. One cycle rewrites the sensor (the runtime's per-tick
//! update), then matches, selects and fires one rule.

use prodc_engine::{NullHost, RunOutcome, Session};
use prodc_ir::{CmpOp, SlotId, TemplateId, Type, Value};

use super::{ProgramBuilder, bind, cmp, int, is, sym, v};

pub struct DecisionLoop {
    pub session: Session,
    sensor: TemplateId,
    tick: i64,
}

impl DecisionLoop {
    pub fn new() -> DecisionLoop {
        let mut pb = ProgramBuilder::new();
        let sensor = pb.template("sensor", &[("dist", Type::Int)]);
        pb.template("phase", &[("p", Type::Symbol)]);
        pb.function("move_to", &[Type::Int], None);
        pb.fact("phase", &[("p", sym("approach"))]);
        pb.fact("sensor", &[("dist", int(100))]);
        pb.rule("approach")
            .pattern("phase", &[("p", is(sym("approach")))])
            .pattern("sensor", &[("dist", bind("d")), ("dist", cmp(CmpOp::Gt, int(5)))])
            .call("move_to", &[v("d")])
            .done();
        pb.rule("grasp")
            .pattern("phase", &[("p", is(sym("approach")))])
            .pattern("sensor", &[("dist", cmp(CmpOp::Le, int(5)))])
            .rewrite("phase", &[("p", sym("grasp"))])
            .done();
        pb.rule("lift")
            .pattern("phase", &[("p", is(sym("grasp")))])
            .rewrite("phase", &[("p", sym("approach"))])
            .done();
        let mut session = Session::new(pb.build()).expect("builds");
        session.reset().expect("reset");
        DecisionLoop { session, sensor, tick: 0 }
    }

    /// One cycle: the sensor reads `tick % 20` (so every 20 ticks the hand gets close, grasps and
    /// lifts), then at most one firing.
    pub fn cycle(&mut self) -> RunOutcome {
        self.tick += 1;
        self.session.rewrite(self.sensor, &[(SlotId(0), Value::Int(self.tick % 20))]).expect("rewrite");
        self.session.run(Some(1), &mut NullHost).expect("runs")
    }
}
