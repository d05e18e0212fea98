//! Work-precision and scaling tables of the simulator.
//!
//! `cargo run --release --example work_precision`
//!
//! Scene: 70 steel beads with a wall, v_imp 1.55 m/s, (α, γ) = (1.74, −4.9), sensors
//! 9, 16, 24, 31, 40, 50, 56, 63, 0–560 µs every 0.2 µs. Error: max |F − F_ref| over the record
//! divided by the peak force, against an rtol 1e-13 solve. Times are medians of repeated runs.

use granfit::chain::material::Material;
use granfit::*;
use std::time::Instant;

fn median_ms(mut f: impl FnMut(), reps: usize) -> f64 {
    let mut t: Vec<f64> = (0..reps)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(|a, b| a.partial_cmp(b).unwrap());
    t[reps / 2]
}

fn main() {
    let p = Params::new(1.74, -4.9);
    let sensors = vec![9, 16, 24, 31, 40, 50, 56, 63];
    let scene = Scene::paper(Material::steel(), 70, 1.55);
    let req = Request::grid(sensors.clone(), 560.0, 0.2, false);
    let reference = simulate(&scene, p, &req, SimSettings::reference()).unwrap();
    println!("| rtol | median ms (forward) | median ms (+sensitivities) | steps | rejected | error / peak |");
    println!("|---|---|---|---|---|---|");
    for rtol in [1e-6, 1e-7, 1e-8, 3e-9, 1e-9, 1e-10] {
        let settings = SimSettings {
            rtol,
            ..Default::default()
        };
        let mut sim = Simulator::new(&scene, settings).unwrap();
        let out = sim.run(p, &req).unwrap();
        let err = out.relative_error(&reference);
        let t_fwd = median_ms(|| drop(sim.run(p, &req).unwrap()), 31);
        let req_s = Request {
            sensitivities: true,
            ..req.clone()
        };
        let t_sens = median_ms(|| drop(sim.run(p, &req_s).unwrap()), 31);
        println!(
            "| {rtol:.0e} | {t_fwd:.2} | {t_sens:.2} | {} | {} | {err:.2e} |",
            out.stats.accepted, out.stats.rejected
        );
    }
    let undamped = Params::new(1.74, 0.0);
    for (label, q) in [
        ("dissipative (α, γ) = (1.74, −4.9)", p),
        ("undamped (α, γ) = (1.74, 0)", undamped),
    ] {
        scaling(label, q);
    }
}

/// Cost against chain length, each run until the wave reaches the last bead.
fn scaling(label: &str, p: Params) {
    println!();
    println!("Scaling, {label} (default settings, forward, sensor at the last bead, until the wave reaches it):");
    println!("| N | until µs | median ms | steps | bead evaluations | ms per bead |");
    println!("|---|---|---|---|---|---|");
    for n in [70usize, 188, 1000, 10000] {
        let scene = Scene::paper(Material::steel(), n, 1.55);
        // Arrival at the last bead: ~6.9 µs per bead at this speed, slower as the wave decays.
        let probe = simulate(
            &scene,
            p,
            &Request::grid(vec![n], 8.0 * n as f64 + 100.0, 1.0, false),
            SimSettings {
                rtol: 1e-6,
                ..Default::default()
            },
        )
        .unwrap();
        let until = probe
            .times_us
            .iter()
            .zip(probe.force.column(0).iter())
            .find(|(_, f)| **f > 0.0)
            .map(|(t, _)| *t)
            .unwrap_or(8.0 * n as f64);
        let req = Request::grid(vec![n], until, 0.2, false);
        let mut sim = Simulator::new(&scene, SimSettings::default()).unwrap();
        let out = sim.run(p, &req).unwrap();
        let reps = if n >= 10000 { 3 } else { 7 };
        let t = median_ms(|| drop(sim.run(p, &req).unwrap()), reps);
        println!(
            "| {n} | {until:.0} | {t:.1} | {} | {} | {:.4} |",
            out.stats.accepted,
            out.stats.bead_evals,
            t / n as f64
        );
    }
}
