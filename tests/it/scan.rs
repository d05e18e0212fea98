//! The paper's valley-intersection estimate against the derivative-based fit, on the bundled
//! synthetic data: they must agree within the grid spacing, and both near the truth.

use granfit::estimate::studies::scan::{scan_experiment, Axis, ScanSettings};
use granfit::estimate::{fit_experiment, FitSettings};
use granfit::io::load_manifest;
use granfit::io::synth::Truth;
use granfit::LawParam;
use std::path::Path;

#[test]
fn valley_intersection_agrees_with_the_fit_within_the_grid_spacing() {
    for name in ["steel-03", "brass-06", "ptfe-08"] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("data/paper/{name}.toml"));
        let exp = load_manifest(&path).unwrap();
        let truth = Truth::load(&Truth::path_for_manifest(&path))
            .unwrap()
            .params();
        let fit = fit_experiment(&exp, &FitSettings::default()).unwrap();
        let (fa, fg) = (fit.alpha().value, fit.gamma().value);
        // A 21 × 21 grid around the fit, as `granfit scan` lays it by default (coarser).
        let alpha = Axis::new(fa - 0.5, fa + 0.5, 21);
        let gamma = Axis::new(1.4 * fg, 0.6 * fg, 21);
        let scan = scan_experiment(&exp, &alpha, &gamma, &ScanSettings::default(), &|| {}).unwrap();
        assert_eq!(scan.sensors.len(), 4);
        assert!(
            scan.sensors.iter().all(|s| s.crossed),
            "{name}: valleys do not cross"
        );
        let (da, dg) = ((scan.alpha - fa).abs(), (scan.gamma - fg).abs());
        assert!(
            da <= alpha.step(),
            "{name}: α paper {} vs fit {fa} (step {})",
            scan.alpha,
            alpha.step()
        );
        assert!(
            dg <= gamma.step(),
            "{name}: γ paper {} vs fit {fg} (step {})",
            scan.gamma,
            gamma.step()
        );
        assert!(
            (scan.alpha - truth.value(LawParam::Alpha)).abs() <= alpha.step(),
            "{name}: α vs truth"
        );
        assert!(
            (scan.gamma - truth.value(LawParam::Gamma)).abs() <= gamma.step(),
            "{name}: γ vs truth"
        );
    }
}
