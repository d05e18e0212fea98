//! Simulate the paper's steel chain at its best-fit (α, γ) and print each sensor's peak.
//!
//! `cargo run --release --example simulate_paper`

use granfit::chain::material::Material;
use granfit::{simulate, LawParam, Params, Request, Scene, SimSettings};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // 70 steel beads (R = 2.38 mm) with a wall, struck at 1.77 m/s.
    let scene = Scene::paper(Material::steel(), 70, 1.77);
    let sensors = vec![9, 16, 24, 31, 40, 50, 56, 63];
    // Sample every 0.2 µs up to 520 µs, with ∂F/∂α, ∂F/∂γ and ∂F/∂v_imp.
    let req = Request::grid(sensors.clone(), 520.0, 0.2, true).with_velocity_sensitivity(true);
    let sim = simulate(
        &scene,
        Params::new(1.81, -5.58),
        &req,
        SimSettings::default(),
    )?;
    println!("bead  peak (N)  at (µs)  dFpeak/dα (N)  dFpeak/dγ (N)  dFpeak/dv (N s/m)");
    for (j, b) in sensors.iter().enumerate() {
        let col = sim.force.column(j);
        let i = col.imax();
        let (da, dg, dv) = (
            sim.dforce_d(LawParam::Alpha).unwrap(),
            sim.dforce_d(LawParam::Gamma).unwrap(),
            sim.dforce_dvelocity.as_ref().unwrap(),
        );
        println!(
            "{b:4}  {:8.3}  {:7.1}  {:13.3}  {:13.3}  {:17.3}",
            col[i],
            sim.times_us[i],
            da[(i, j)],
            dg[(i, j)],
            dv[(i, j)]
        );
    }
    println!("{:?}", sim.stats);
    Ok(())
}
