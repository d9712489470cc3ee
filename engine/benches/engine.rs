//! Matching throughput: alpha filtering, hashed joins, negation, modify loops and Miss Manners.
//! Run: `cargo bench -p prodc-engine -- --warm-up-time 1 --measurement-time 3`.
//! Every routine returns its session, so that dropping it is not part of the measurement.

#[path = "../tests/support/mod.rs"]
mod support;

use std::hint::black_box;
use std::sync::Arc;

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use prodc_engine::{NullHost, Session};
use prodc_ir::{CmpOp, Program, TemplateId, Type, Value};
use support::{ProgramBuilder, bind, cmp, int, is, v};

/// A deterministic pseudo-random sequence (xorshift64*), so every run inserts the same facts.
struct Rng(u64);

impl Rng {
    fn below(&mut self, n: u64) -> i64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) % n) as i64
    }
}

fn session(p: &Arc<Program>) -> Session {
    Session::new(p.clone()).expect("builds")
}

fn insert_all(s: &mut Session, facts: &[(TemplateId, Vec<Value>)]) {
    for (t, slots) in facts {
        s.insert(*t, slots.clone()).expect("insert");
    }
}

/// 1,000 rules, each testing `kind == i` (plus a range test), over 100,000 facts.
fn alpha_filtering(c: &mut Criterion) {
    let mut pb = ProgramBuilder::new();
    let item = pb.template("item", &[("kind", Type::Int), ("value", Type::Int)]);
    for i in 0..1000 {
        pb.rule(&format!("kind_{i}"))
            .pattern("item", &[("kind", is(int(i))), ("value", cmp(CmpOp::Gt, int(50)))])
            .done();
    }
    let p = pb.build();
    let mut rng = Rng(7);
    let facts: Vec<_> =
        (0..100_000).map(|n| (item, vec![Value::Int(rng.below(2000)), Value::Int(n % 100)])).collect();
    let mut g = c.benchmark_group("alpha");
    g.sample_size(10);
    g.throughput(Throughput::Elements(facts.len() as u64));
    g.bench_function("1000_rules_100k_facts", |b| {
        b.iter_batched(
            || session(&p),
            |mut s| {
                insert_all(&mut s, &facts);
                s
            },
            BatchSize::LargeInput,
        )
    });
    g.finish();
}

fn join_program(three: bool) -> (Arc<Program>, [TemplateId; 3]) {
    let mut pb = ProgramBuilder::new();
    let a = pb.template("a", &[("k", Type::Int), ("v", Type::Int)]);
    let b = pb.template("b", &[("k", Type::Int), ("j", Type::Int)]);
    let c = pb.template("c", &[("j", Type::Int), ("v", Type::Int)]);
    let mut r = pb.rule("join");
    r.pattern("a", &[("k", bind("k"))]).pattern("b", &[("k", is(v("k"))), ("j", bind("j"))]);
    if three {
        r.pattern("c", &[("j", is(v("j")))]);
    }
    r.done();
    (pb.build(), [a, b, c])
}

/// Hashed equality joins: each fact joins with about one partner.
fn joins(c: &mut Criterion) {
    for three in [false, true] {
        let (p, [a, b, cc]) = join_program(three);
        let mut g = c.benchmark_group(if three { "join3" } else { "join2" });
        g.sample_size(10);
        for n in [10_000usize, 100_000, 1_000_000] {
            let per = if three { n / 3 } else { n / 2 } as i64;
            let mut facts = Vec::with_capacity(n);
            for i in 0..per {
                facts.push((a, vec![Value::Int(i), Value::Int(i)]));
                facts.push((b, vec![Value::Int(i), Value::Int(i)]));
                if three {
                    facts.push((cc, vec![Value::Int(i), Value::Int(i)]));
                }
            }
            g.throughput(Throughput::Elements(facts.len() as u64));
            g.bench_function(format!("{n}_facts"), |bch| {
                bch.iter_batched(
                    || session(&p),
                    |mut s| {
                        insert_all(&mut s, &facts);
                        s
                    },
                    BatchSize::PerIteration,
                )
            });
        }
        g.finish();
    }
}

/// `a(k), not b(k)`: insert 10,000 a's, then a b for each (every activation goes), then
/// retract the b's (every activation comes back). Elements: working-memory changes.
fn negation(c: &mut Criterion) {
    let mut pb = ProgramBuilder::new();
    let a = pb.template("a", &[("k", Type::Int)]);
    let b = pb.template("b", &[("k", Type::Int)]);
    pb.rule("unblocked")
        .pattern("a", &[("k", bind("k"))])
        .not(|r| {
            r.pattern("b", &[("k", is(v("k")))]);
        })
        .done();
    let p = pb.build();
    let n = 10_000;
    let mut g = c.benchmark_group("negation");
    g.sample_size(10);
    g.throughput(Throughput::Elements(3 * n as u64));
    g.bench_function("10k_block_unblock", |bch| {
        bch.iter_batched(
            || session(&p),
            |mut s| {
                for k in 0..n {
                    s.insert(a, vec![Value::Int(k)]).expect("insert");
                }
                let bs: Vec<_> = (0..n).map(|k| s.insert(b, vec![Value::Int(k)]).expect("insert")).collect();
                for f in bs {
                    s.retract(f).expect("retract");
                }
                black_box(s.agenda().len());
                s
            },
            BatchSize::LargeInput,
        )
    });
    g.finish();
}

/// 1,000 counters, each counted up to 100 by a rule that joins it with its limit fact:
/// 100,000 firings, each a modify. Elements: firings.
fn modify_loop(c: &mut Criterion) {
    let mut pb = ProgramBuilder::new();
    let counter = pb.template("counter", &[("id", Type::Int), ("n", Type::Int)]);
    let limit = pb.template("limit", &[("id", Type::Int), ("max", Type::Int)]);
    pb.rule("count")
        .fact_pattern("f", "counter", &[("id", bind("id")), ("n", bind("n"))])
        .pattern("limit", &[("id", is(v("id"))), ("max", cmp(CmpOp::Gt, v("n")))])
        .modify("f", "counter", &[("n", v("n").add(int(1)))])
        .done();
    let p = pb.build();
    let mut g = c.benchmark_group("modify");
    g.sample_size(10);
    g.throughput(Throughput::Elements(100_000));
    g.bench_function("1000_counters_x100", |bch| {
        bch.iter_batched(
            || {
                let mut s = session(&p);
                for id in 0..1000 {
                    s.insert(counter, vec![Value::Int(id), Value::Int(0)]).expect("insert");
                    s.insert(limit, vec![Value::Int(id), Value::Int(100)]).expect("insert");
                }
                s
            },
            |mut s| {
                let out = s.run(None, &mut NullHost).expect("runs");
                assert_eq!(out.fired, 100_000);
                s
            },
            BatchSize::LargeInput,
        )
    });
    g.finish();
}

/// Miss Manners: running to `halt` (facts loaded in the setup). Elements: rules fired.
/// Manners 128 takes tens of seconds per run here, so its ten samples run only with
/// `PRODC_BENCH_MANNERS_128=1`.
fn manners(c: &mut Criterion) {
    let mut g = c.benchmark_group("manners");
    g.sample_size(10);
    let mut sizes = vec![(16, 183u64), (32, 623), (64, 2_271)];
    if std::env::var_os("PRODC_BENCH_MANNERS_128").is_some() {
        sizes.push((128, 8_639));
    }
    for (n, fired) in sizes {
        g.throughput(Throughput::Elements(fired));
        g.bench_function(format!("manners_{n}"), |bch| {
            bch.iter_batched(
                || support::manners::session(n).1,
                |mut s| {
                    let out = s.run(None, &mut NullHost).expect("runs");
                    assert_eq!(out.fired, fired);
                    s
                },
                BatchSize::PerIteration,
            )
        });
    }
    g.finish();
}

/// One pick-and-place decision cycle (`support::decision`): rewrite the sensor fact, match,
/// select and fire one rule. Elements: cycles.
fn decision_cycle(c: &mut Criterion) {
    let mut dl = support::decision::DecisionLoop::new();
    let mut g = c.benchmark_group("decision");
    g.throughput(Throughput::Elements(1));
    g.bench_function("rewrite_match_fire", |b| b.iter(|| black_box(dl.cycle())));
    g.finish();
}

/// Making Manners' session (no facts): compiling its rules into the network (`Session::new`)
/// against loading the network from its image's bytes, as from a compiled file.
fn load(c: &mut Criterion) {
    let program = support::manners::program().build();
    let bytes = Session::new(program.clone()).expect("builds").network_image().to_bytes();
    let mut g = c.benchmark_group("load");
    g.bench_function("manners_from_rules", |b| b.iter(|| Session::new(program.clone()).expect("builds")));
    g.bench_function("manners_from_image", |b| {
        b.iter(|| {
            let image = prodc_engine::NetworkImage::from_bytes(black_box(&bytes)).expect("decodes");
            Session::from_image(program.clone(), image).expect("loads")
        })
    });
    g.finish();
}

criterion_group!(benches, alpha_filtering, joins, negation, modify_loop, manners, decision_cycle, load);
criterion_main!(benches);
