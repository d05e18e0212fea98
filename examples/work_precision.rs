//! Work-precision and scaling tables of the simulator, and the work-precision figure
//! (docs/work_precision.svg and .png).
//!
//! `cargo run --release --example work_precision`
//!
//! Scene: 70 steel beads with a wall, v_imp 1.55 m/s, (α, γ) = (1.74, −4.9), sensors
//! 9, 16, 24, 31, 40, 50, 56, 63, 0–560 µs every 0.2 µs. Error: max |F − F_ref| over the record
//! divided by the peak force, against an rtol 1e-13 solve. Times are medians of repeated runs.
//! Each method (DOPRI5, DOP853) runs at each tolerance, forward and with both sensitivities.

use granfit::chain::material::Material;
use granfit::figures::{save_work_precision, WorkPrecisionRow};
use granfit::ode::Method;
use granfit::*;
use std::path::Path;
use std::time::Instant;

fn median_ms(mut f: impl FnMut(), reps: usize) -> f64 {
    median(
        (0..reps)
            .map(|_| {
                let start = Instant::now();
                f();
                start.elapsed().as_secs_f64() * 1e3
            })
            .collect(),
    )
}

/// The median (the upper one of an even count).
fn median(mut t: Vec<f64>) -> f64 {
    t.sort_by(|a, b| a.total_cmp(b));
    t[t.len() / 2]
}

fn main() {
    let p = Params::new(1.74, -4.9);
    let sensors = vec![9, 16, 24, 31, 40, 50, 56, 63];
    let scene = Scene::paper(Material::steel(), 70, 1.55);
    let req = Request::grid(sensors.clone(), 560.0, 0.2, false);
    let reference = simulate(&scene, p, &req, SimSettings::reference()).unwrap();
    let mut rows = Vec::new();
    for method in [Method::Dopri5, Method::Dop853] {
        rows.extend(work_precision_table(method, &scene, p, &req, &reference));
    }
    let docs = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs");
    let title = "Work-precision: 70 steel beads, v_imp 1.55 m/s, (α, γ) = (1.74, −4.9)";
    let written = save_work_precision(&rows, title, &docs).unwrap();
    for path in written {
        println!("wrote {}", path.display());
    }
    let undamped = Params::new(1.74, 0.0);
    for (label, q) in [
        ("dissipative (α, γ) = (1.74, −4.9)", p),
        ("undamped (α, γ) = (1.74, 0)", undamped),
    ] {
        scaling(label, q);
    }
}

/// One method's table at each tolerance: steps, error, and the median times forward and
/// with both sensitivities (returned as the figure's rows). The timings are taken in
/// `ROUNDS` interleaved rounds over the tolerances, so that a burst of load on the shared
/// machine spreads over all of them instead of shifting one.
fn work_precision_table(
    method: Method,
    scene: &Scene,
    p: Params,
    req: &Request,
    reference: &Simulation,
) -> Vec<WorkPrecisionRow> {
    const ROUNDS: usize = 7;
    const REPS: usize = 11;
    let req_s = Request {
        sensitivities: true,
        ..req.clone()
    };
    let rtols = [1e-6, 1e-7, 1e-8, 3e-9, 1e-9, 1e-10];
    let mut sims: Vec<Simulator> = rtols
        .iter()
        .map(|&rtol| {
            let settings = SimSettings {
                rtol,
                method,
                ..Default::default()
            };
            Simulator::new(scene, settings).unwrap()
        })
        .collect();
    let mut times = vec![(Vec::new(), Vec::new()); rtols.len()];
    for _ in 0..ROUNDS {
        for (sim, (fwd, sens)) in sims.iter_mut().zip(times.iter_mut()) {
            fwd.push(median_ms(|| drop(sim.run(p, req).unwrap()), REPS));
            sens.push(median_ms(|| drop(sim.run(p, &req_s).unwrap()), REPS));
        }
    }
    println!();
    println!("{method:?}:");
    println!("| rtol | median ms (forward) | median ms (+sensitivities) | steps | rejected | error / peak |");
    println!("|---|---|---|---|---|---|");
    let mut rows = Vec::new();
    for ((rtol, sim), (fwd, sens)) in rtols.into_iter().zip(&mut sims).zip(times) {
        let out = sim.run(p, req).unwrap();
        let error = out.relative_error(reference);
        // The sensitivities ride outside the error test, so F should be the forward run's.
        let error_s = sim.run(p, &req_s).unwrap().relative_error(reference);
        if error_s != error {
            println!("(rtol {rtol:.0e}: with sensitivities the error is {error_s:.2e})");
        }
        let (t_fwd, t_sens) = (median(fwd), median(sens));
        println!(
            "| {rtol:.0e} | {t_fwd:.2} | {t_sens:.2} | {} | {} | {error:.2e} |",
            out.stats.accepted, out.stats.rejected
        );
        for (sensitivities, median_ms, error) in [(false, t_fwd, error), (true, t_sens, error_s)] {
            rows.push(WorkPrecisionRow {
                method,
                sensitivities,
                rtol,
                median_ms,
                error,
            });
        }
    }
    rows
}

/// Cost against chain length, each run until the wave reaches the last bead.
fn scaling(label: &str, p: Params) {
    println!();
    println!("Scaling, {label} (default settings, forward, sensor at the last bead, until the wave reaches it):");
    println!("| N | until µs | median ms | steps | bead evaluations | ms per bead | without the dependence cut: ms, bead evaluations |");
    println!("|---|---|---|---|---|---|---|");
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
        let uncut = SimSettings {
            dependence_cut: false,
            ..Default::default()
        };
        let mut sim_uncut = Simulator::new(&scene, uncut).unwrap();
        let out = sim.run(p, &req).unwrap();
        let out_uncut = sim_uncut.run(p, &req).unwrap();
        let reps = if n >= 10000 { 3 } else { 7 };
        // Interleaved, so that load on the machine falls on both alike.
        let (mut t, mut t_uncut) = (Vec::new(), Vec::new());
        for _ in 0..reps {
            t.push(median_ms(|| drop(sim.run(p, &req).unwrap()), 1));
            t_uncut.push(median_ms(|| drop(sim_uncut.run(p, &req).unwrap()), 1));
        }
        let (t, t_uncut) = (median(t), median(t_uncut));
        println!(
            "| {n} | {until:.0} | {t:.1} | {} | {} | {:.4} | {t_uncut:.1}, {} |",
            out.stats.accepted,
            out.stats.bead_evals,
            t / n as f64,
            out_uncut.stats.bead_evals
        );
    }
}
