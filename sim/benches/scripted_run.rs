//! Criterion bench: one full scripted pick-and-place (about 12 s simulated) per iteration.

use criterion::{Criterion, criterion_group, criterion_main};
use prodc_sim::script::pick_and_place;
use prodc_sim::{Scene, SceneConfig};

fn scripted_run(c: &mut Criterion) {
    let mut group = c.benchmark_group("sim");
    group.sample_size(10);
    group.bench_function("scripted_pick_and_place_seed0", |b| {
        b.iter(|| {
            let mut scene = Scene::new(SceneConfig::default()).expect("valid config");
            pick_and_place(&mut scene).expect("scripted run");
            scene.time()
        })
    });
    group.finish();
}

criterion_group!(benches, scripted_run);
criterion_main!(benches);
