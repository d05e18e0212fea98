//! `granfit design`: the standard deviations a fit would report on a recording of a scene
//! before it is recorded, the identifiability of the parameters, the best sensors for an
//! estimate, and a campaign's precision (`granfit::estimate::studies::design`).
//!
//! Exit codes: 2 for bad input (a manifest that does not load, a bad option), 1 when the
//! design cannot be evaluated (its scene cannot be simulated, or it determines nothing).

use super::{failure, input_error, option_failure, output_file, Failure, Opts};
use granfit::estimate::studies::design::{
    design_document, per_velocity, run_design, sensor_sweep, DesignRun, DesignSettings,
};
use granfit::estimate::{FitError, FitSettings};
use granfit::figures::design::{budget_figure, sensor_figure, velocity_figure};
use granfit::io::{load_manifest, Experiment};
use granfit::options::design::DesignOptions;
use std::io::Write;
use std::path::{Path, PathBuf};

/// `granfit design`'s arguments: the manifest and the options of the library's table.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Experiment manifest (TOML): its scene; with recordings, their sensors and times are the
    /// defaults.
    manifest: PathBuf,
    #[command(flatten)]
    options: Opts<DesignOptions>,
}

fn design_failure(e: FitError) -> Failure {
    match e {
        FitError::Settings(m) => input_error(m.to_string()),
        e => failure(e.to_string()),
    }
}

/// Runs `granfit design`.
pub fn run(a: Args) -> Result<(), Failure> {
    let c = a.options.read()?;
    let (settings, d) = c.settings().map_err(option_failure)?;
    let scene = load_manifest(&a.manifest).map_err(|e| input_error(e.to_string()))?;
    let what = |e: FitError| {
        let f = design_failure(e);
        Failure {
            message: format!("{}: {}", a.manifest.display(), f.message),
            ..f
        }
    };
    let run = run_design(&scene, &settings, &d, c.search().as_ref()).map_err(what)?;
    let json = format!("{:#}\n", design_document(&run));
    if let Some(out) = &c.out {
        write_outputs(&scene, &settings, &d, &run, out, &json).map_err(|f| {
            if f.code == 2 {
                f
            } else {
                Failure {
                    message: format!("{}: {}", a.manifest.display(), f.message),
                    ..f
                }
            }
        })?;
    }
    let text = if c.json {
        json
    } else {
        text_report(&scene.name, &run)
    };
    std::io::stdout()
        .write_all(text.as_bytes())
        .map_err(|e| failure(format!("cannot write to stdout: {e}")))
}

/// Writes the figures and the JSON into `out` (never over an input).
fn write_outputs(
    scene: &Experiment,
    settings: &FitSettings,
    d: &DesignSettings,
    run: &DesignRun,
    out: &Path,
    json: &str,
) -> Result<(), Failure> {
    let (p, each) = (&run.prediction, &run.per_velocity);
    std::fs::create_dir_all(out)
        .map_err(|e| failure(format!("cannot create {}: {e}", out.display())))?;
    let beads: Vec<usize> = (1..=scene.chain.beads).collect();
    let sweep =
        sensor_sweep(scene, settings, d, &p.sensors, &beads).map_err(|e| failure(e.to_string()))?;
    let velocities = if each.is_empty() {
        let v = scene.chain.impact_velocity_m_s;
        let sweep = DesignSettings {
            velocities: Some((0..9).map(|k| v * (0.6 + 0.1 * k as f64)).collect()),
            ..d.clone()
        };
        per_velocity(scene, settings, &sweep, &p.sensors).map_err(|e| failure(e.to_string()))?
    } else {
        each.to_vec()
    };
    let figures = [
        ("design-sensors", sensor_figure(&scene.name, p, &sweep)),
        ("design-velocity", velocity_figure(&scene.name, &velocities)),
        ("design-budget", budget_figure(&scene.name, p)),
    ];
    for (stem, fig) in &figures {
        for ext in ["svg", "png"] {
            let path = output_file(scene, out, &format!("{stem}.{ext}"))?;
            fig.save(&path).map_err(|e| failure(e.to_string()))?;
        }
    }
    let path = output_file(scene, out, "design.json")?;
    granfit::io::files::write_atomic(&path, json)
        .map_err(|e| failure(format!("cannot write {}: {e}", path.display())))
}

/// The text report: the design, each parameter's predicted sd, the law's budget, the law's
/// correlation, the weakest combination, warnings, and each velocity alone.
fn text_report(name: &str, run: &DesignRun) -> String {
    let (p, each) = (&run.prediction, &run.per_velocity);
    let evaluations = run.choice.as_ref().map(|c| c.0.evaluations);
    let beads: Vec<String> = p.sensors.iter().map(usize::to_string).collect();
    let vs: Vec<String> = p.velocities.iter().map(|v| format!("{v}")).collect();
    let mut s = format!(
        "design of {name}: sensors {} ({}), {} m/s × {} shot{}, noise sd {} N\n",
        beads.join(","),
        match evaluations {
            Some(n) => format!("chosen, {n} designs evaluated"),
            None => "given".into(),
        },
        vs.join(", "),
        p.shots,
        if p.shots == 1 { "" } else { "s" },
        p.noise_sd_n
            .first()
            .map_or("–".into(), |v| format!("{v:.4}"))
    );
    s.push_str(&format!(
        "{:<16} {:>12} {:>14}\n",
        "param", "value", "predicted sd"
    ));
    let law = p.budget.len();
    let shown = if p.parameters.len() > law + 12 {
        law + 12
    } else {
        p.parameters.len()
    };
    for q in &p.parameters[..shown] {
        s.push_str(&format!(
            "{:<16} {:>12.6} {:>14.4e}\n",
            q.name, q.value, q.predicted_std
        ));
    }
    if shown < p.parameters.len() {
        s.push_str(&format!(
            "… {} more nuisances (--json lists them)\n",
            p.parameters.len() - shown
        ));
    }
    let f = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{v:.3e}"));
    s.push_str("budget: statistical, velocity, gains, rc, trigger → total\n");
    for (n, b) in &p.budget {
        s.push_str(&format!(
            "  {n:<8} {:.3e}, {}, {}, {}, {} → {:.3e}\n",
            b.statistical,
            f(b.velocity),
            f(b.gains),
            f(b.rc),
            f(b.trigger),
            b.total
        ));
    }
    if law >= 2 {
        s.push_str(&format!(
            "correlation {}–{}: {:+.3}\n",
            p.parameters[0].name, p.parameters[1].name, p.correlation[0][1]
        ));
    }
    s.push_str(&format!("identifiability: {}\n", p.identifiability.weakest));
    for w in &p.warnings {
        s.push_str(&format!("warning: {w}\n"));
    }
    for q in each {
        let sd: Vec<String> = q.parameters[..law]
            .iter()
            .map(|x| format!("{} {:.3e}", x.name, x.predicted_std))
            .collect();
        s.push_str(&format!(
            "  at {} m/s alone: {}\n",
            q.velocities[0],
            sd.join(", ")
        ));
    }
    s
}
