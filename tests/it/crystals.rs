//! Crystals (issue 10, part 4): patterns, strikers, walls and static load, from the manifest to
//! the forces (`docs/model.md`, "Crystals: patterns, strikers, walls, static load").
//!
//! The forces are checked against calculations that share no code with the simulator: the
//! two-sphere Hertz stiffness and masses written out here, the peak force of a head-on
//! collision from energy conservation, and a hand-written fixed-step RK4 of a dimer chain.

use crate::reference;

use granfit::chain::model::Chain;
use granfit::chain::scene::{Scene, WallContact, WallMaterial};
use granfit::chain::statics::G_MM_MS2;
use granfit::io::{parse_manifest, Experiment};
use granfit::LawParam;
use granfit::{Params, Request, SimSettings, Simulator};
use std::path::{Path, PathBuf};

/// Table I: (mass of a 2.38 mm bead in g, E in GPa, ν).
const STEEL: (f64, f64, f64) = (0.45, 193.0, 0.30);
const BRASS: (f64, f64, f64) = (0.48, 103.0, 0.34);

/// The experiment of manifest `text` (as if at `crystal.toml`).
fn experiment(text: &str) -> Experiment {
    let path = Path::new("crystal.toml");
    let m = parse_manifest(text.as_bytes(), path).unwrap_or_else(|e| panic!("{e}"));
    Experiment::from_manifest(m, path).unwrap_or_else(|e| panic!("{e}"))
}

/// Mass (g) of a bead of radius `r` (mm) of material `m`, by its density.
fn mass(m: (f64, f64, f64), r: f64) -> f64 {
    m.0 * (r / 2.38f64).powi(3)
}

/// 1/E* (mm²/N) of one body of material `m`.
fn compliance(m: (f64, f64, f64)) -> f64 {
    (1.0 - m.2 * m.2) / (m.1 * 1e3)
}

/// Hertz k (N/mm^{3/2}) of two spheres.
fn k_spheres(a: (f64, f64, f64), ra: f64, b: (f64, f64, f64), rb: f64) -> f64 {
    4.0 / 3.0 / (compliance(a) + compliance(b)) * (ra * rb / (ra + rb)).sqrt()
}

/// Peak of samples `f` (spacing `h`) by a parabola through the largest and its neighbours:
/// (value, fractional index).
fn peak(f: &[f64]) -> (f64, f64) {
    let i = (1..f.len() - 1)
        .max_by(|&a, &b| f[a].total_cmp(&f[b]))
        .unwrap();
    let (a, b, c) = (f[i - 1], f[i], f[i + 1]);
    let d = 0.5 * (a - c) / (a - 2.0 * b + c);
    (b - 0.25 * (a - c) * d, i as f64 + d)
}

fn column(m: &nalgebra::DMatrix<f64>, j: usize) -> Vec<f64> {
    m.column(j).iter().copied().collect()
}

/// A brass striker (R = 3 mm) on one steel bead, and a steel striker on one brass bead (a
/// dimer's contact): the peak contact force of the head-on collision follows from energy
/// conservation, F_max = k δ_max^{3/2}, δ_max = (5 μ v² / (4 k))^{2/5}.
#[test]
fn head_on_collision_peak_force_from_energy() {
    let v = 1.2;
    let cases = [
        (
            "material = \"steel\"\n[striker]\nmaterial = \"brass\"\nradius_mm = 3.0\n",
            (BRASS, 3.0),
            STEEL,
        ),
        (
            "pattern = [\"brass\"]\n[striker]\nmaterial = \"steel\"\n",
            (STEEL, 2.38),
            BRASS,
        ),
    ];
    for (keys, (striker, rs), bead) in cases {
        let text = format!("beads = 1\nwall = false\nimpact_velocity_m_s = {v}\n{keys}");
        let exp = experiment(&text);
        let mut req = Request::grid(vec![1], 40.0, 0.02, false);
        req.contacts = vec![1];
        let mut sim = Simulator::new(&exp.scene(), SimSettings::reference()).unwrap();
        let run = sim.run(Params::new(1.0, 0.0), &req).unwrap();
        let (f_peak, _) = peak(&column(&run.contact_force, 0));

        let k = k_spheres(striker, rs, bead, 2.38);
        let (m0, m1) = (mass(striker, rs), mass(bead, 2.38));
        let mu = m0 * m1 / (m0 + m1);
        let d_max = (5.0 * mu * v * v / (4.0 * k)).powf(0.4);
        let f_max = k * d_max.powf(1.5);
        let err = (f_peak - f_max).abs() / f_max;
        println!("{keys:?}: F_max {f_max:.6} N, simulated {f_peak:.6} N, error {err:.2e}");
        assert!(err <= 1e-6, "peak {f_peak} vs {f_max}: {err:e}");
    }
}

/// A hand-written RK4 (fixed step) of the elastic chain: positions and velocities of beads
/// 0..=N, contact stiffness `k[c]` (c = 1..=N, N+1 the wall), masses `m`. Returns the contact
/// forces at every multiple of `every` steps.
fn rk4_contacts(
    m: &[f64],
    k: &[f64],
    v0: f64,
    h: f64,
    steps: usize,
    every: usize,
) -> Vec<Vec<f64>> {
    let n = m.len() - 1;
    let forces = |y: &[f64]| -> Vec<f64> {
        (0..=n + 1)
            .map(|c| {
                let d = match c {
                    0 => 0.0,
                    c if c <= n => y[c - 1] - y[c],
                    _ => y[n],
                };
                if d > 0.0 {
                    k[c] * d.powf(1.5)
                } else {
                    0.0
                }
            })
            .collect()
    };
    let deriv = |y: &[f64], v: &[f64]| -> (Vec<f64>, Vec<f64>) {
        let f = forces(y);
        let a = (0..=n).map(|i| (f[i] - f[i + 1]) / m[i]).collect();
        (v.to_vec(), a)
    };
    let mut y = vec![0.0; n + 1];
    let mut v = vec![0.0; n + 1];
    v[0] = v0;
    let mut out = vec![forces(&y)];
    let axpy = |x: &[f64], a: f64, d: &[f64]| -> Vec<f64> {
        x.iter().zip(d).map(|(x, d)| x + a * d).collect()
    };
    for s in 1..=steps {
        let (k1y, k1v) = deriv(&y, &v);
        let (k2y, k2v) = deriv(&axpy(&y, h / 2.0, &k1y), &axpy(&v, h / 2.0, &k1v));
        let (k3y, k3v) = deriv(&axpy(&y, h / 2.0, &k2y), &axpy(&v, h / 2.0, &k2v));
        let (k4y, k4v) = deriv(&axpy(&y, h, &k3y), &axpy(&v, h, &k3v));
        for i in 0..=n {
            y[i] += h / 6.0 * (k1y[i] + 2.0 * k2y[i] + 2.0 * k3y[i] + k4y[i]);
            v[i] += h / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i]);
        }
        if s % every == 0 {
            out.push(forces(&y));
        }
    }
    out
}

/// A 4-bead steel–brass dimer struck by a steel bead against a flat steel wall: every contact
/// force against the independent RK4, ≤ 1e-6 of the peak.
#[test]
fn dimer_chain_matches_independent_rk4() {
    let v = 1.0;
    let exp = experiment(&format!(
        "pattern = [\"steel\", \"brass\"]\nbeads = 4\nimpact_velocity_m_s = {v}\n\
         [wall]\nmaterial = \"steel\"\n"
    ));
    let r = 2.38;
    let mats = [STEEL, STEEL, BRASS, STEEL, BRASS];
    let m: Vec<f64> = mats.iter().map(|&x| mass(x, r)).collect();
    let mut k = vec![0.0];
    k.extend((1..=4).map(|c| k_spheres(mats[c - 1], r, mats[c], r)));
    // Sphere on a flat: R* = R, E* from both materials.
    k.push(4.0 / 3.0 / (compliance(BRASS) + compliance(STEEL)) * r.sqrt());

    let (until_us, step_us): (f64, f64) = (120.0, 0.5);
    let h_us: f64 = 0.002;
    let every = (step_us / h_us).round() as usize;
    let reference = rk4_contacts(
        &m,
        &k,
        v,
        h_us * 1e-3,
        (until_us / h_us).round() as usize,
        every,
    );
    let mut req = Request::grid(vec![1], until_us, step_us, false);
    req.contacts = (1..=5).collect();
    let mut sim = Simulator::new(&exp.scene(), SimSettings::reference()).unwrap();
    let run = sim.run(Params::new(1.0, 0.0), &req).unwrap();
    assert_eq!(run.contact_force.nrows(), reference.len());
    let peak_force = run.contact_force.max();
    let mut worst: f64 = 0.0;
    for (i, row) in reference.iter().enumerate() {
        for (c, f) in row.iter().enumerate().skip(1) {
            worst = worst.max((run.contact_force[(i, c - 1)] - f).abs());
        }
    }
    // The wall really was hit.
    assert!(run.contact_force.column(4).max() > 0.1 * peak_force);
    println!(
        "dimer: peak {peak_force:.4} N, max |F - F_rk4| / peak = {:.2e}",
        worst / peak_force
    );
    assert!(worst <= 1e-6 * peak_force, "{:e}", worst / peak_force);
}

/// A flat wall of the beads' own material is √2 × the bead–bead stiffness (an independent
/// chain code's convention); a rigid one 2√2 ×; `wall = true` the paper's 1 ×.
#[test]
fn flat_wall_stiffness() {
    let base = "material = \"steel\"\nbeads = 5\nimpact_velocity_m_s = 1.0\n";
    let ratio = |wall: &str| {
        let c = Chain::new(&experiment(&format!("{base}{wall}")).scene()).unwrap();
        c.k[6] / c.k[5]
    };
    let sqrt2 = 2f64.sqrt();
    assert!((ratio("wall = true\n") - 1.0).abs() < 1e-15);
    assert!((ratio("[wall]\nmaterial = \"steel\"\n") / sqrt2 - 1.0).abs() < 1e-14);
    assert!((ratio("[wall]\nrigid = true\n") / (2.0 * sqrt2) - 1.0).abs() < 1e-14);
    let custom = "[wall]\nname = \"like-steel\"\nyoung_gpa = 193\npoisson = 0.3\n";
    assert!((ratio(custom) / sqrt2 - 1.0).abs() < 1e-14);
    // The library's own: the same through Scene::with_wall.
    let steel = granfit::chain::material::Material::steel();
    let scene = Scene::uniform(steel.clone(), 5, 2.38, true, 1.0)
        .with_wall(WallContact::Flat(WallMaterial::from(&steel)));
    let c = Chain::new(&scene).unwrap();
    assert!((c.k[6] / c.k[5] / sqrt2 - 1.0).abs() < 1e-14);
}

/// The static equilibrium is an equilibrium: with a precompressed chain and a striker at
/// (almost) rest (1e-12 m/s: its own contact force stays below 1e-13 N over the run), every contact and sensor holds its static force (before the impact too), to
/// 1e-9 of it; with tilt, every chain bead's acceleration vanishes at the static state.
#[test]
fn static_equilibrium_holds_still() {
    let f0: f64 = 2.0;
    let exp = experiment(&format!(
        "material = \"steel\"\nbeads = 20\nimpact_velocity_m_s = 1e-12\nprecompression_n = {f0}\n"
    ));
    let scene = exp.scene();
    let chain = Chain::new(&scene).unwrap();
    let statics = chain.statics.clone().expect("a static load");
    let times: Vec<f64> = (-2..=400).map(|i| i as f64).collect();
    let req = Request {
        sensors: (1..=20).collect(),
        times_us: times,
        sensitivities: false,
        velocity_sensitivity: false,
        contacts: (1..=21).collect(),
    };
    // At the reference tolerance: the integrator's own error (about rtol × the compressions)
    // is then far below the check.
    let mut sim = Simulator::new(&scene, SimSettings::reference()).unwrap();
    let run = sim.run(Params::new(1.81, -5.58), &req).unwrap();
    let mut worst: f64 = 0.0;
    for i in 0..run.times_us.len() {
        for c in 1..=21 {
            worst = worst.max((run.contact_force[(i, c - 1)] - statics.force[c]).abs());
        }
        for n in 1..=20 {
            let read = 0.5 * (statics.force[n] + statics.force[n + 1]);
            worst = worst.max((run.force[(i, n - 1)] - read).abs());
        }
    }
    println!("precompressed chain at rest: max |F - F_static| = {worst:.2e} N (F0 = {f0} N)");
    assert!(worst <= 1e-9 * f0, "{worst:e}");
    // Every contact carries F0 (no tilt).
    assert!((statics.force[21] - f0).abs() < 1e-15 && statics.force[1] == 0.0);

    // Tilted by 4° and precompressed: the chain beads are balanced at the static state; the
    // striker (not resting on the chain) feels g sin θ.
    let tilted = experiment(
        "pattern = [\"steel\", \"brass\"]\nbeads = 30\nimpact_velocity_m_s = 1.0\n\
         precompression_n = 0.5\ntilt_deg = 4\n[wall]\nrigid = true\n",
    );
    let chain = Chain::new(&tilted.scene()).unwrap();
    let s = chain.statics.clone().unwrap();
    let z = chain.initial_state(2);
    let mut dz = vec![0.0; z.len()];
    chain.rhs(&Params::new(1.81, -5.58), &z, &mut dz);
    let g = G_MM_MS2 * 4f64.to_radians().sin();
    let scale = s.max_force() / chain.mass[1];
    for n in 1..=30 {
        assert!(
            dz[2 * n + 1].abs() <= 1e-12 * scale,
            "bead {n}: {}",
            dz[2 * n + 1]
        );
    }
    assert!((dz[1] - g).abs() <= 1e-15);
    // The wall carries F0 plus the weight share of all 30 beads.
    let weight: f64 = chain.mass[1..].iter().sum::<f64>() * g;
    assert!((s.force[31] / (0.5 + weight) - 1.0).abs() < 1e-14);
}

/// Nesterenko's solitary wave in a precompressed chain (`docs/model.md`, "Crystals"): speed
/// `V_s = c0 sqrt((4/15)(3 + 2 f^{5/3} − 5 f^{2/3})) / (f^{2/3} − 1)`, f = F_m / F0, measured
/// between two contacts far apart. The formula is the long-wave (continuum) limit: a wave a few
/// beads wide travels faster than it says by about 1% (1.2% at F0 = 0 in the model document's
/// reference figures), so the check is 2%. Measured: +0.20% at f = 5.3, −0.13% at f = 2.3.
#[test]
fn precompressed_wave_speed() {
    let f0: f64 = 5.0;
    for v_imp in [0.6, 0.25] {
        let exp = experiment(&format!(
        "material = \"steel\"\nbeads = 130\nimpact_velocity_m_s = {v_imp}\nprecompression_n = {f0}\n"
    ));
        let scene = exp.scene();
        let chain = Chain::new(&scene).unwrap();
        let (c1, c2) = (40, 100);
        let step_us = 0.05;
        let mut req = Request::grid(vec![1], 800.0, step_us, false);
        req.contacts = vec![c1, c2];
        let mut sim = Simulator::new(&scene, SimSettings::reference()).unwrap();
        let run = sim.run(Params::new(1.0, 0.0), &req).unwrap();
        let (f1, i1) = peak(&column(&run.contact_force, 0));
        let (f2, i2) = peak(&column(&run.contact_force, 1));
        let two_r = 2.0 * 2.38;
        let v_measured = (c2 - c1) as f64 * two_r / ((i2 - i1) * step_us * 1e-3);
        let f_m = 0.5 * (f1 + f2);
        let k = chain.k[c1];
        let m = chain.mass[c1];
        let big_k = 1.5 * k.powf(2.0 / 3.0) * f0.powf(1.0 / 3.0);
        let c0 = two_r * (big_k / m).sqrt();
        let f = f_m / f0;
        let x = f.powf(2.0 / 3.0);
        let v_theory =
            c0 * ((4.0 / 15.0) * (3.0 + 2.0 * f.powf(5.0 / 3.0) - 5.0 * x)).sqrt() / (x - 1.0);
        let rel = v_measured / v_theory - 1.0;
        println!(
        "precompressed wave: F0 {f0} N, F_m {f_m:.3} N (f = {f:.3}; {f1:.3}, {f2:.3}), c0 {c0:.1} m/s, \
         V measured {v_measured:.2} m/s, Nesterenko {v_theory:.2} m/s ({:+.2}%)",
        100.0 * rel
    );
        assert!(f > 1.5, "a solitary wave, not a linear one: f = {f}");
        // Nearly steady: a weaker wave still sheds a tail (3% over 60 beads at f = 2.3).
        assert!((f1 / f2 - 1.0).abs() < 0.05, "a steady wave: {f1} vs {f2}");
        assert!(rel.abs() < 0.02, "{rel}");
    }
}

/// A unique empty folder for this test.
fn scratch(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("granfit-crystals-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

const FULL: &str = r#"name = "crystal"
pattern = ["steel", "mybrass", "ptfe"]
beads = 12
radius_mm = 2.5
impact_velocity_m_s = 0.9
precompression_n = 1.5
tilt_deg = 4.0

[materials.mybrass]
mass_g = 0.5
young_gpa = 100
poisson = 0.33

[striker]
name = "heavy"
mass_g = 0.9
young_gpa = 150
poisson = 0.29
radius_mm = 3.1

[wall]
name = "anvil"
young_gpa = 210
poisson = 0.28
"#;

/// Every crystal key survives the manifest's own write → load, and `granfit synth --scene`.
#[test]
fn manifests_round_trip_through_synth_scene() {
    let dir = scratch("roundtrip");
    let input = dir.join("in.toml");
    std::fs::write(&input, FULL).unwrap();
    let original = granfit::io::load_manifest(&input).unwrap();
    let c = &original.crystal;
    assert_eq!(c.pattern.len(), 3);
    assert_eq!(
        (c.pattern[1].name.as_str(), c.pattern[1].mass_g),
        ("mybrass", 0.5)
    );
    let striker = c.striker.as_ref().unwrap();
    assert_eq!(
        (striker.material.name.as_str(), striker.radius_mm),
        ("heavy", 3.1)
    );
    let support = &c.support;
    assert!(matches!(&support.wall_contact, WallContact::Flat(w) if w.name == "anvil"));
    assert_eq!((support.precompression_n, support.tilt_deg), (1.5, 4.0));

    // The manifest as parsed writes itself back to the same manifest.
    let parsed = parse_manifest(FULL.as_bytes(), &input).unwrap();
    let rewritten = parse_manifest(parsed.to_toml_string().as_bytes(), &input).unwrap();
    assert_eq!(rewritten, parsed);

    // The library's write → load.
    let text = original.to_manifest().to_toml_string();
    let again = experiment(&text);
    assert_eq!(
        (&again.chain, &again.crystal),
        (&original.chain, &original.crystal),
        "{text}"
    );

    // Through the CLI.
    let out = dir.join("out");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_granfit"))
        .args([
            "synth",
            out.to_str().unwrap(),
            "--scene",
            input.to_str().unwrap(),
        ])
        .args([
            "--alpha",
            "1.5",
            "--gamma",
            "-3",
            "--record-us",
            "80",
            "--sensors",
            "3,8",
        ])
        .args(["--name", "crys", "--noise", "0"])
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let synth = granfit::io::load_manifest(&out.join("crys.toml")).unwrap();
    assert_eq!(synth.chain, original.chain);
    assert_eq!(synth.crystal, original.crystal);
    let truth = std::fs::read_to_string(out.join("crys.truth.json")).unwrap();
    assert!(
        truth.contains("\"crystal\"") && truth.contains("\"tilt_deg\": 4.0"),
        "{truth}"
    );
    // The recording starts from the static force.
    let traces = synth.traces.unwrap();
    let s = Chain::new(&original.scene()).unwrap().statics.unwrap();
    let read = 0.5 * (s.force[3] + s.force[4]);
    assert!(
        (traces.forces[0][0] - read).abs() <= 1e-4,
        "{} vs {read}",
        traces.forces[0][0]
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Old manifests load as before: no crystal, the uniform scene.
#[test]
fn old_manifests_are_uniform_chains() {
    let exp = experiment("material = \"brass\"\nbeads = 7\nimpact_velocity_m_s = 1.0\n");
    assert!(exp.crystal.is_uniform());
    assert_eq!(exp.scene(), exp.chain.scene());
    let text = exp.to_manifest().to_toml_string();
    assert!(
        !text.contains("pattern") && !text.contains("[wall]"),
        "{text}"
    );
}

/// Each bad input: its message, with the line (and a "did you mean" for names).
#[test]
fn bad_crystal_input() {
    let base = "beads = 4\nimpact_velocity_m_s = 1.0\n";
    let cases: [(&str, usize, &[&str]); 11] = [
        ("pattern = [\"steel\", \"brss\"]\n", 3, &["pattern", "did you mean \"brass\""]),
        (
            "pattern = [\"steel\", \"mybras\"]\n[materials.mybrass]\nmass_g = 0.5\nyoung_gpa = 100\npoisson = 0.3\n",
            3,
            &["did you mean \"mybrass\""],
        ),
        (
            "material = \"steel\"\n[striker]\nmaterial = \"brass\"\nmass_g = 0.4\n",
            5,
            &["striker.material", "not both"],
        ),
        (
            "material = \"steel\"\npattern = [\"steel\"]\n",
            4,
            &["pattern", "not both"],
        ),
        ("material = \"steel\"\nprecompression_n = -1\n", 4, &["precompression_n", ">= 0 N"]),
        ("material = \"steel\"\ntilt_deg = 90\n", 4, &["tilt_deg", "[0, 90)"]),
        ("material = \"steel\"\ntilt_deg = -2\n", 4, &["tilt_deg", "[0, 90)"]),
        ("material = \"steel\"\n[striker]\nradius = 3\n", 5, &["[striker]", "did you mean `radius_mm`"]),
        ("material = \"steel\"\n[wall]\nrigidd = true\n", 5, &["[wall]", "did you mean `rigid`"]),
        (
            "pattern = [\"x\"]\n[materials.x]\nmass_g = 0.5\nyoungs_modulus = 100\npoisson = 0.3\n",
            6,
            &["[materials.x]", "did you mean `young_gpa`"],
        ),
        (
            "material = \"steel\"\nwall = false\nprecompression_n = 1\n",
            5,
            &["precompression_n", "needs the wall"],
        ),
    ];
    for (keys, line, wants) in cases {
        let text = format!("{base}{keys}");
        let e = parse_manifest(text.as_bytes(), Path::new("bad.toml"))
            .map(|m| Experiment::from_manifest(m, Path::new("bad.toml")))
            .err()
            .unwrap_or_else(|| panic!("accepted:\n{text}"));
        let msg = e.to_string();
        assert!(msg.starts_with("bad.toml:"), "{msg}");
        assert_eq!(e.line, Some(line), "{msg}");
        for w in wants {
            assert!(msg.contains(w), "{msg} lacks {w}");
        }
    }
    // The CLI: exit 2, the file and line first.
    let dir = scratch("bad");
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, format!("{base}pattern = [\"stel\"]\n")).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_granfit"))
        .args([
            "synth",
            dir.join("out").to_str().unwrap(),
            "--scene",
            bad.to_str().unwrap(),
        ])
        .args(["--alpha", "1.5", "--gamma", "-3"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("bad.toml:3") && stderr.contains("did you mean \"steel\""),
        "{stderr}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Tilted, precompressed dimer against a flat wall, struck, without dissipation: kinetic +
/// Hertz + the static forces' potential (`Chain::energy`) is conserved.
#[test]
fn energy_is_conserved_under_a_static_load() {
    let exp = experiment(
        "pattern = [\"steel\", \"brass\"]\nbeads = 16\nimpact_velocity_m_s = 0.8\n\
         precompression_n = 1.0\ntilt_deg = 10\n[wall]\nmaterial = \"brass\"\n",
    );
    let scene = exp.scene();
    let chain = Chain::new(&scene).unwrap();
    let e0 = chain.energy(&chain.initial_state(2), 2);
    let req = Request::grid(vec![1], 300.0, 1.0, false);
    let mut sim = Simulator::new(&scene, SimSettings::reference()).unwrap();
    let run = sim.run(Params::new(1.0, 0.0), &req).unwrap();
    let e1 = chain.energy(&run.final_state, 2);
    let kinetic0 = 0.5 * chain.mass[0] * 0.8 * 0.8;
    println!(
        "energy under a static load: {e0:.9} -> {e1:.9} (drift {:.1e} of the impact's)",
        (e1 - e0) / kinetic0
    );
    assert!(((e1 - e0) / kinetic0).abs() < 1e-8);
}

/// ∂F/∂α, ∂F/∂γ of a precompressed, tilted dimer (the paper's sensors and horizon on 20 beads,
/// contacts opening behind the wave and at the wall), against the 4-point central difference of
/// tight forward solves (as `tests/simulator.rs` does for the paper's chain): relative error
/// ≤ 1e-5. The step h = 2.5e-4 (× |γ| for γ) is where the stencil's truncation at samples next
/// to a contact switch (F is only C¹ in θ there) and the solver noise (∝ 1/h) are both below
/// it: measured 5.2e-6 (α) and 2.9e-6 (γ); 2e-3 gives ~1e-4 (truncation), 6e-5 ~4e-5 (noise).
#[test]
fn sensitivities_under_a_static_load_match_finite_differences() {
    let exp = experiment(
        "pattern = [\"steel\", \"brass\"]\nbeads = 20\nimpact_velocity_m_s = 1.6\n\
         precompression_n = 0.3\ntilt_deg = 4\n",
    );
    let scene = exp.scene();
    let req = Request::grid(vec![3, 8, 15, 20], 220.0, 0.2, true);
    let fwd = Request {
        sensitivities: false,
        ..req.clone()
    };
    let (settings, exact) = reference::fd_settings();
    let (a, g) = (1.81, -5.58);
    let sim = granfit::simulate(&scene, Params::new(a, g), &req, settings).unwrap();
    for (which, analytic) in [
        (0, sim.dforce_d(LawParam::Alpha).unwrap().clone()),
        (1, sim.dforce_d(LawParam::Gamma).unwrap().clone()),
    ] {
        let h = 2.5e-4 * if which == 0 { 1.0 } else { g.abs() };
        let at = |d: f64| {
            let p = if which == 0 {
                Params::new(a + d, g)
            } else {
                Params::new(a, g + d)
            };
            granfit::simulate(&scene, p, &fwd, exact).unwrap().force
        };
        let fd = ((at(h) - at(-h)) * 8.0 - (at(2.0 * h) - at(-2.0 * h))) / (12.0 * h);
        let rel = (&fd - &analytic).norm() / analytic.norm();
        println!("static load, param {which}: relative error {rel:.2e}");
        assert!(rel < 1e-5, "param {which}: {rel:e}");
    }
}

/// A precompressed, tilted chain's recording is fitted with the default pre-pulse baseline: the
/// sensors' static reading is part of the model, so the baseline removes only the offset beyond
/// it, and (α, γ) are recovered within 4 of their sd.
#[test]
fn precompressed_recording_is_fitted_with_the_default_baseline() {
    use granfit::chain::material::Material;
    use granfit::chain::scene::Support;
    use granfit::estimate::{fit_experiment, FitSettings};
    use granfit::io::synth::{synthesize_crystal, SynthSettings, SynthSpec};
    use granfit::io::Crystal;
    let crystal = Crystal {
        support: Support {
            precompression_n: 2.0,
            tilt_deg: 4.0,
            ..Default::default()
        },
        ..Default::default()
    };
    let truth = Params::new(1.5, -3.0);
    let spec = SynthSpec::paper("loaded", Material::steel(), 1.2);
    let settings = SynthSettings {
        noise_frac: 0.01,
        seed: 5,
        resolution_n: 0.0,
        ..Default::default()
    };
    let (exp, _) = synthesize_crystal(&spec, &crystal, truth, &settings).unwrap();
    let r = fit_experiment(&exp, &FitSettings::default()).unwrap();
    for (name, e, t) in [
        ("alpha", r.alpha(), truth.value(LawParam::Alpha)),
        ("gamma", r.gamma(), truth.value(LawParam::Gamma)),
    ] {
        let sd = e.std.expect("an sd");
        assert!(
            (e.value - t).abs() <= 4.0 * sd,
            "{name}: {} ± {sd} vs {t}",
            e.value
        );
    }
    // The baselines found are the offsets beyond the static reading: none was added.
    for b in &r.baselines[0] {
        assert!(
            b.value_n.abs() < 0.05,
            "bead {}: baseline {} N",
            b.bead,
            b.value_n
        );
    }
}
