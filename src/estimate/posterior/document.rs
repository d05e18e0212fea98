//! What a posterior run writes: its JSON document ([`SampleReport::document`], the
//! `granfit sample --json` output and `granfit.sample`'s dict) and its draws as CSV
//! ([`SampleReport::draws_csv`]: a row per draw, `chain`, `draw`, then a column per parameter).

use super::run::SampleReport;
use serde_json::{json, Value};

/// A number for JSON: non-finite values are `null` (JSON has no NaN).
fn num(v: f64) -> Value {
    if v.is_finite() {
        json!(v)
    } else {
        Value::Null
    }
}

impl SampleReport {
    /// The JSON document (see the module docs; keys in `docs/posterior.md`).
    pub fn document(&self) -> Value {
        let parameters: Vec<Value> = self
            .summary
            .iter()
            .map(|p| {
                let mut v = json!({
                    "name": p.name,
                    "mean": num(p.mean),
                    "sd": num(p.sd),
                    "q05": num(p.q05),
                    "q50": num(p.q50),
                    "q95": num(p.q95),
                    "rhat": num(p.rhat),
                    "ess_bulk": num(p.ess_bulk),
                    "ess_tail": num(p.ess_tail),
                    "laplace_mean": num(p.laplace_mean),
                    "laplace_std": num(p.laplace_std),
                    "fit_estimate": num(p.fit_estimate),
                    "fit_std": num(p.fit_std),
                });
                if let Some(prior) = &p.prior {
                    v["prior"] = json!(prior);
                }
                v
            })
            .collect();
        let chains: Vec<Value> = self
            .chains
            .iter()
            .zip(&self.e_bfmi)
            .map(|(c, e)| {
                json!({
                    "divergences": c.divergences,
                    "max_depth_hits": c.max_depth_hits,
                    "mean_tree_depth": c.mean_depth(),
                    "step_size": num(c.step_size),
                    "e_bfmi": num(*e),
                    "evaluations": c.counters.evaluations,
                    "failed_evaluations": c.counters.failed,
                })
            })
            .collect();
        let s = &self.settings;
        json!({
            "name": self.fit.name,
            "law": self.fit.law.name(),
            "parameters": parameters,
            "divergences": self.divergences(),
            "chains": s.chains,
            "draws": s.draws,
            "tune": s.tune,
            "seed": s.seed,
            "max_depth": s.max_depth,
            "per_chain": chains,
            "evaluations": self.evaluations(),
            "warnings": self.warnings,
            "seconds": self.seconds,
            "fit_seconds": self.fit.seconds,
        })
    }

    /// The draws as CSV: `chain,draw,<parameter names>`, one row per kept draw.
    pub fn draws_csv(&self) -> String {
        let mut s = String::from("chain,draw");
        for p in self.parameters.iter() {
            s.push(',');
            s.push_str(&p.name);
        }
        s.push('\n');
        let mut buf = zmij::Buffer::new();
        for (c, chain) in self.chains.iter().enumerate() {
            for (d, x) in chain.draws.iter().enumerate() {
                s.push_str(&format!("{c},{d}"));
                for v in x.iter() {
                    s.push(',');
                    s.push_str(buf.format(*v));
                }
                s.push('\n');
            }
        }
        s
    }
}
