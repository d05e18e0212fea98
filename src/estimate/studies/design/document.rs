//! The `granfit design --json` document of a design request ([`design_document`]).

use super::run::DesignRun;
use super::types::Prediction;

/// The `granfit design --json` document: `parameters[{name, value, predicted_std, budget}]`
/// (a budget for the law's parameters), `correlation`, `identifiability{names, eigenvalues,
/// eigenvectors, weakest}`, `design{sensors, velocities, shots, noise_sd_n}`, `warnings`, with
/// several velocities `per_velocity[{velocity, parameters}]`, and when choosing sensors the
/// `candidates` (beads) and `choice{candidates, chosen, target, merit, evaluations}`.
pub fn design_document(run: &DesignRun) -> serde_json::Value {
    use serde_json::{json, Value};
    let p = &run.prediction;
    let per_velocity = &run.per_velocity;
    let num = |v: f64| if v.is_finite() { json!(v) } else { Value::Null };
    let params = |p: &Prediction| -> Vec<Value> {
        p.parameters
            .iter()
            .map(|q| {
                let mut o = json!({
                    "name": q.name,
                    "value": num(q.value),
                    "predicted_std": num(q.predicted_std),
                });
                if let Some((_, b)) = p.budget.iter().find(|(n, _)| *n == q.name) {
                    o["budget"] = serde_json::to_value(b).unwrap_or(Value::Null);
                }
                o
            })
            .collect()
    };
    let mut doc = json!({
        "parameters": params(p),
        "correlation": p.correlation.iter().map(|r| r.iter().map(|v| num(*v)).collect::<Vec<_>>()).collect::<Vec<_>>(),
        "identifiability": {
            "names": p.identifiability.names,
            "eigenvalues": p.identifiability.eigenvalues.iter().map(|v| num(*v)).collect::<Vec<_>>(),
            "eigenvectors": p.identifiability.eigenvectors,
            "weakest": p.identifiability.weakest,
        },
        "design": {
            "sensors": p.sensors,
            "velocities": p.velocities,
            "shots": p.shots,
            "noise_sd_n": p.noise_sd_n,
        },
        "warnings": p.warnings,
    });
    if !per_velocity.is_empty() {
        doc["per_velocity"] = per_velocity
            .iter()
            .map(|q| json!({"velocity": q.velocities[0], "parameters": params(q)}))
            .collect();
    }
    if let Some((c, candidates, target)) = &run.choice {
        doc["candidates"] = json!(candidates);
        doc["choice"] = json!({
            "candidates": candidates,
            "chosen": c.sensors,
            "target": target,
            "merit": num(c.merit),
            "evaluations": c.evaluations,
        });
    }
    doc
}
