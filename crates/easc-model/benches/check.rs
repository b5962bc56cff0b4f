//! Check time of a generated 1,001-component model (77 control structures of 13 components,
//! 1,309 connections): YAML parse + typed parse + every metamodel rule. Target: < 100 ms.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let src = easc_model::testing::fleet_model(77);
    let (ast, d) = easc_model::check_str(&src, "fleet.yaml");
    assert!(d.is_empty(), "{d}");
    assert_eq!(ast.unwrap().components.len(), 1001);
    let mut g = c.benchmark_group("model_check");
    g.sample_size(30);
    g.bench_function("check_1001_components", |b| {
        b.iter(|| {
            let (ast, d) = easc_model::check_str(black_box(&src), "fleet.yaml");
            assert!(d.is_empty());
            ast
        })
    });
    let paper = include_str!("../../../examples/paper-ideal.yaml");
    g.bench_function("check_paper_ideal_12_components", |b| {
        b.iter(|| easc_model::check_str(black_box(paper), "paper-ideal.yaml"))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
