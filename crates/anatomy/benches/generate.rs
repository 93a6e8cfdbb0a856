//! Generator speed: one case from a seed (target < 20 ms in release, the env builds cases
//! often), one built-in case with Table 1 targets (uncached), and one augmentation.

use std::hint::black_box;

use anatomy::{augment, builtin_case, builtin_params, generate, GeneratorParams, BUILTIN_SPECS};
use criterion::{criterion_group, criterion_main, Criterion};

fn bench(c: &mut Criterion) {
    let p = GeneratorParams::default();
    let mut seed = 0u64;
    c.bench_function("generate/default_seed", |b| {
        b.iter(|| {
            seed += 1;
            black_box(generate(&p, seed).unwrap())
        })
    });
    let spec = &BUILTIN_SPECS[6];
    let bp = builtin_params(spec);
    c.bench_function("generate/vasc07_targets", |b| {
        b.iter(|| black_box(generate(&bp, spec.seed).unwrap()))
    });
    let case = builtin_case("vasc03").unwrap();
    let mut s = 0u64;
    c.bench_function("augment/vasc03", |b| {
        b.iter(|| {
            s += 1;
            black_box(augment(&case, s, 0.7, 1.3).unwrap())
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
