//! Criterion benchmarks: `cargo bench`. Each case prints its solver statistics once, then is
//! timed. The same cases print JSON figures with `cargo run --release --example bench`.

use criterion::{criterion_group, criterion_main, Criterion};

use clutchwork::modeling::ModelError;
use clutchwork::models::benchmarks::{
    chain_burst_case, chain_case, coupled_clutches_case, idle_sweep, vehicle_case, Case,
};
use clutchwork::models::paper::run::Start;

fn timed(c: &mut Criterion, name: &str, case: &Case) {
    match case.run() {
        Ok(r) => eprintln!("{name}: {:?}", r.stats),
        Err(e) => eprintln!("{name} failed: {e}"),
    }
    c.bench_function(name, |b| b.iter(|| case.run()));
}

fn single_runs(c: &mut Criterion) {
    // A hub DC motor locking onto a vehicle held by static rolling resistance, and a direct
    // start breaking that resistance away: 20 s at rtol 1e-6 with 100 Hz output.
    let clutch = vehicle_case(Start::Clutch { idle_rpm: 30.0 }).expect("the vehicle builds");
    timed(c, "vehicle_clutch_start", &clutch);
    let direct = vehicle_case(Start::Direct).expect("the vehicle builds");
    timed(c, "vehicle_direct_start", &direct);
    let msl = coupled_clutches_case().expect("CoupledClutches builds");
    timed(c, "coupled_clutches", &msl);
}

fn sweeps(c: &mut Criterion) {
    let mut g = c.benchmark_group("idle_sweep_121");
    g.sample_size(10);
    g.bench_function("serial", |b| b.iter(|| idle_sweep(false)));
    g.bench_function("parallel", |b| b.iter(|| idle_sweep(true)));
    g.finish();
}

/// A built model's initial mode, flattened and compiled: its number of states.
fn first_mode(case: Result<Case, ModelError>) -> Result<usize, ModelError> {
    let case = case?;
    let d = case.system.initial_discretes(0.0);
    case.system.mode(&d).map(|m| m.n_states())
}

fn build(c: &mut Criterion) {
    c.bench_function("build_vehicle", |b| {
        b.iter(|| first_mode(vehicle_case(Start::Clutch { idle_rpm: 30.0 })))
    });
    let mut g = c.benchmark_group("build_chain");
    g.sample_size(10);
    g.bench_function("n1000", |b| b.iter(|| first_mode(chain_case(1000))));
    g.finish();
}

fn scale(c: &mut Criterion) {
    let mut g = c.benchmark_group("chain");
    g.sample_size(10);
    // Every run builds its modes afresh: the cost per simulated second includes them.
    for n in [10usize, 100, 1000] {
        g.bench_function(format!("n{n}"), |b| {
            b.iter(|| chain_case(n).map(|case| case.run().map(|r| r.stats.steps)))
        });
    }
    for n in [10usize, 100] {
        g.bench_function(format!("burst_n{n}"), |b| {
            b.iter(|| chain_burst_case(n).map(|case| case.run().map(|r| r.stats.steps)))
        });
    }
    g.finish();
}

criterion_group!(benches, single_runs, sweeps, build, scale);
criterion_main!(benches);
