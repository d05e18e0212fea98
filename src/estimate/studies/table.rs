//! The paper's Table I over a batch: one row per material ([`MaterialRow`]: m, E, ν, α ± sd and
//! γ ± sd over the experiments, n, the pooled fit and the paper's protocol), as CSV
//! ([`write_table_csv`]) and as text ([`table_text`]); `docs/model.md` §11.

use super::protocol::Summary;
use crate::chain::material::Material;
use crate::estimate::report::{pm, PooledEntry};
use serde::Serialize;

/// One material's row: Table I's columns, the pooled fit and (optionally) the paper's
/// per-sensor protocol.
#[derive(Debug, Clone, Serialize)]
pub struct MaterialRow<'a> {
    /// The material's name.
    pub material: String,
    /// Table I's m: the mass (g) of one bead of the material's reference radius.
    pub mass_g: f64,
    /// Young's modulus E (GPa).
    pub young_gpa: f64,
    /// Poisson ratio ν.
    pub poisson: f64,
    /// Mean ± standard deviation over the experiments' joint fits.
    #[serde(flatten)]
    pub summary: Summary,
    /// The pooled fit, when one was run and succeeded.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pooled: Option<PooledEntry<'a>>,
    /// Mean ± standard deviation over experiments of the paper's per-sensor averages.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub paper: Option<Summary>,
}

impl MaterialRow<'_> {
    /// The row of material `m` with the joint fits' `summary`, without pooled fit or protocol.
    pub fn new(m: &Material, summary: Summary) -> Self {
        MaterialRow {
            material: m.name.clone(),
            mass_g: m.mass_g,
            young_gpa: m.young_gpa,
            poisson: m.poisson,
            summary,
            pooled: None,
            paper: None,
        }
    }
}

/// Writes Table-I rows as CSV (header included; empty cells for missing values).
pub fn write_table_csv<W: std::io::Write>(rows: &[MaterialRow], out: W) -> csv::Result<()> {
    let mut w = csv::Writer::from_writer(out);
    w.write_record([
        "material",
        "mass_g",
        "young_gpa",
        "poisson",
        "alpha_mean",
        "alpha_sd",
        "gamma_mean",
        "gamma_sd",
        "n",
        "pooled_alpha",
        "pooled_alpha_std",
        "pooled_gamma",
        "pooled_gamma_std",
        "paper_alpha_mean",
        "paper_alpha_sd",
        "paper_gamma_mean",
        "paper_gamma_sd",
    ])?;
    let f = |v: Option<f64>| {
        v.filter(|x| x.is_finite())
            .map_or(String::new(), |x| x.to_string())
    };
    for r in rows {
        let sm = &r.summary;
        let p = r.pooled.map(|p| p.report);
        let pp = r.paper.as_ref();
        w.write_record([
            r.material.clone(),
            r.mass_g.to_string(),
            r.young_gpa.to_string(),
            r.poisson.to_string(),
            f(Some(sm.alpha_mean)),
            f(Some(sm.alpha_std)),
            f(Some(sm.gamma_mean)),
            f(Some(sm.gamma_std)),
            sm.n.to_string(),
            f(p.map(|p| p.alpha().value)),
            f(p.and_then(|p| p.alpha().std)),
            f(p.map(|p| p.gamma().value)),
            f(p.and_then(|p| p.gamma().std)),
            f(pp.map(|p| p.alpha_mean)),
            f(pp.map(|p| p.alpha_std)),
            f(pp.map(|p| p.gamma_mean)),
            f(pp.map(|p| p.gamma_std)),
        ])?;
    }
    w.flush()?;
    Ok(())
}

/// Table-I rows as a readable text table.
pub fn table_text(rows: &[MaterialRow]) -> String {
    let paper = rows.iter().any(|r| r.paper.is_some());
    let pooled = rows.iter().any(|r| r.pooled.is_some());
    let mut s = format!(
        "{:<9} {:>7} {:>7} {:>5}  {:>19} {:>19} {:>3}",
        "material", "m (g)", "E (GPa)", "ν", "α ± sd", "γ ± sd", "n"
    );
    if pooled {
        s.push_str(&format!(
            "  {:>19} {:>19}",
            "pooled α ± se", "pooled γ ± se"
        ));
    }
    if paper {
        s.push_str(&format!("  {:>19} {:>19}", "paper α ± sd", "paper γ ± sd"));
    }
    s.push('\n');
    for r in rows {
        let sm = &r.summary;
        s.push_str(&format!(
            "{:<9} {:>7} {:>7} {:>5}  {:>19} {:>19} {:>3}",
            r.material,
            r.mass_g,
            r.young_gpa,
            r.poisson,
            pm(sm.alpha_mean, Some(sm.alpha_std), 4),
            pm(sm.gamma_mean, Some(sm.gamma_std), 4),
            sm.n
        ));
        if pooled {
            match &r.pooled {
                Some(p) => s.push_str(&format!(
                    "  {:>19} {:>19}",
                    pm(p.report.alpha().value, p.report.alpha().std, 4),
                    pm(p.report.gamma().value, p.report.gamma().std, 4)
                )),
                None => s.push_str(&format!("  {:>19} {:>19}", "–", "–")),
            }
        }
        if paper {
            match &r.paper {
                Some(p) => s.push_str(&format!(
                    "  {:>19} {:>19}",
                    pm(p.alpha_mean, Some(p.alpha_std), 4),
                    pm(p.gamma_mean, Some(p.gamma_std), 4)
                )),
                None => s.push_str(&format!("  {:>19} {:>19}", "–", "–")),
            }
        }
        s.push('\n');
    }
    s
}
