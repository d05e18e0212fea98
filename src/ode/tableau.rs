//! Butcher tableaux of the embedded explicit Runge–Kutta pairs, as data.
//!
//! Each [`Tableau`] holds everything the integrator needs to know about a method: the nodes and
//! coupling coefficients of every stage (the solution stages, the FSAL stage and the stages that
//! serve only the dense output), the error estimator, the continuous-extension weights and the
//! constants of the step-size controller. Coefficients from Hairer, Nørsett & Wanner, *Solving
//! Ordinary Differential Equations I*, §II.5 (DOPRI5, DOP853) and §II.6 (dense output), as in
//! Hairer's Fortran codes `dopri5.f` and `dop853.f`.

/// The local error estimate of an embedded pair.
#[derive(Debug, Clone, Copy)]
pub enum ErrorEstimate {
    /// One embedded solution: `err_i = h Σ_j e_j k_j[i]`, norm `sqrt(mean((err_i / sc_i)²))`
    /// (DOPRI5).
    Embedded(&'static [f64]),
    /// DOP853's blend of a 5th- and a 3rd-order estimate, `E_q[i] = Σ_j e^{(q)}_j k_j[i]`, norm
    /// `|h| S₅ / sqrt(n (S₅ + 0.01 S₃))` with `S_q = Σ_i (E_q[i] / sc_i)²`.
    Blended {
        /// The weights `e^{(5)}_j` of the 5th-order estimate.
        e5: &'static [f64],
        /// The weights `e^{(3)}_j` of the 3rd-order estimate.
        e3: &'static [f64],
    },
}

/// Constants of the PI step-size controller (Hairer's defaults for each pair).
#[derive(Debug, Clone, Copy)]
pub struct ControllerConstants {
    /// `1 / (q + 1)` with q the order of the error estimate.
    pub exponent: f64,
    /// Default PI stabilisation exponent β.
    pub beta: f64,
    /// Lower bound of `h / h_new` after an accepted step: the step grows at most `1 / fac_min`
    /// times.
    pub fac_min: f64,
    /// Upper bound of `h / h_new` after an accepted step: the step shrinks at most `fac_max`
    /// times.
    pub fac_max: f64,
}

/// One embedded Runge–Kutta pair with its dense output.
#[derive(Debug)]
pub struct Tableau {
    /// The method's name (`DOPRI5`, `DOP853`).
    pub name: &'static str,
    /// Order of the propagated solution.
    pub order: u32,
    /// Node `c_s` of every stage.
    pub c: &'static [f64],
    /// Row s holds `a_{s,0..s}` (trailing zeros omitted); row [`Tableau::fsal`] is the solution
    /// weight b.
    pub a: &'static [&'static [f64]],
    /// Index of the FSAL stage, the derivative at the end of the step: stages `1..fsal` advance
    /// the step, stages after `fsal` serve only the dense output.
    pub fsal: usize,
    /// How the local error is estimated.
    pub error: ErrorEstimate,
    /// Rows of the continuous extension's own weights: `rcont[3 + m] = h Σ_j dense[m][j] k_j`
    /// (the first three coefficients are the cubic Hermite part shared by both pairs).
    pub dense: &'static [&'static [f64]],
    /// The step-size controller's constants for this pair.
    pub controller: ControllerConstants,
}

impl Tableau {
    /// Number of stages, dense-only ones included.
    pub fn stages(&self) -> usize {
        self.c.len()
    }
    /// Number of dense-output coefficients per component.
    pub fn dense_len(&self) -> usize {
        3 + self.dense.len()
    }
}

/// Dormand–Prince 5(4): 6 evaluations per step (FSAL), 4th-order dense output at no extra cost.
#[rustfmt::skip]
pub static DOPRI5: Tableau = Tableau {
    name: "DOPRI5",
    order: 5,
    c: &[0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0],
    a: &[
        &[],
        &[1.0 / 5.0],
        &[3.0 / 40.0, 9.0 / 40.0],
        &[44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0],
        &[19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0],
        &[9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0],
        &[35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0],
    ],
    fsal: 6,
    error: ErrorEstimate::Embedded(&[
        71.0 / 57600.0, 0.0, -71.0 / 16695.0, 71.0 / 1920.0,
        -17253.0 / 339200.0, 22.0 / 525.0, -1.0 / 40.0,
    ]),
    dense: &[&[
        -12715105075.0 / 11282082432.0, 0.0, 87487479700.0 / 32700410799.0,
        -10690763975.0 / 1880347072.0, 701980252875.0 / 199316789632.0, -1453857185.0 / 822651844.0,
        69997945.0 / 29380423.0,
    ]],
    controller: ControllerConstants { exponent: 0.2, beta: 0.04, fac_min: 0.1, fac_max: 5.0 },
};

/// Dormand–Prince 8(5,3): 12 evaluations per step (FSAL), and 3 more for the 7th-order dense
/// output. Stages 0..=11 advance the solution, stage 12 is the FSAL evaluation at the new point,
/// stages 13..=15 serve only the dense output.
#[rustfmt::skip]
pub static DOP853: Tableau = Tableau {
    name: "DOP853",
    order: 8,
    c: &[
        0.0, 0.05260015195876773, 0.0789002279381516, 0.1183503419072274,
        0.2816496580927726, 0.3333333333333333, 0.25, 0.3076923076923077,
        0.6512820512820513, 0.6, 0.8571428571428571, 1.0,
        1.0, 0.1, 0.2, 0.7777777777777778,
    ],
    a: &[
        &[],
        &[0.05260015195876773],
        &[0.0197250569845379, 0.0591751709536137],
        &[0.02958758547680685, 0.0, 0.08876275643042054],
        &[0.2413651341592667, 0.0, -0.8845494793282861, 0.924834003261792],
        &[0.037037037037037035, 0.0, 0.0, 0.17082860872947386, 0.12546768756682242],
        &[0.037109375, 0.0, 0.0, 0.17025221101954405, 0.06021653898045596, -0.017578125],
        &[0.03709200011850479, 0.0, 0.0, 0.17038392571223998, 0.10726203044637328, -0.015319437748624402, 0.008273789163814023],
        &[0.6241109587160757, 0.0, 0.0, -3.3608926294469414, -0.868219346841726, 27.59209969944671, 20.154067550477894, -43.48988418106996],
        &[0.47766253643826434, 0.0, 0.0, -2.4881146199716677, -0.590290826836843, 21.230051448181193, 15.279233632882423, -33.28821096898486, -0.020331201708508627],
        &[-0.9371424300859873, 0.0, 0.0, 5.186372428844064, 1.0914373489967295, -8.149787010746927, -18.52006565999696, 22.739487099350505, 2.4936055526796523, -3.0467644718982196],
        &[2.273310147516538, 0.0, 0.0, -10.53449546673725, -2.0008720582248625, -17.9589318631188, 27.94888452941996, -2.8589982771350235, -8.87285693353063, 12.360567175794303, 0.6433927460157636],
        &[0.054293734116568765, 0.0, 0.0, 0.0, 0.0, 4.450312892752409, 1.8915178993145003, -5.801203960010585, 0.3111643669578199, -0.1521609496625161, 0.20136540080403034, 0.04471061572777259],
        &[0.056167502283047954, 0.0, 0.0, 0.0, 0.0, 0.0, 0.25350021021662483, -0.2462390374708025, -0.12419142326381637, 0.15329179827876568, 0.00820105229563469, 0.007567897660545699, -0.008298],
        &[0.03183464816350214, 0.0, 0.0, 0.0, 0.0, 0.028300909672366776, 0.053541988307438566, -0.05492374857139099, 0.0, 0.0, -0.00010834732869724932, 0.0003825710908356584, -0.00034046500868740456, 0.1413124436746325],
        &[-0.42889630158379194, 0.0, 0.0, 0.0, 0.0, -4.697621415361164, 7.683421196062599, 4.06898981839711, 0.3567271874552811, 0.0, 0.0, 0.0, -0.0013990241651590145, 2.9475147891527724, -9.15095847217987],
    ],
    fsal: 12,
    error: ErrorEstimate::Blended {
        e5: &[0.01312004499419488, 0.0, 0.0, 0.0, 0.0, -1.2251564463762044, -0.4957589496572502, 1.6643771824549864, -0.35032884874997366, 0.3341791187130175, 0.08192320648511571, -0.022355307863886294],
        e3: &[-0.18980075407240762, 0.0, 0.0, 0.0, 0.0, 4.450312892752409, 1.8915178993145003, -5.801203960010585, -0.4226823213237919, -0.1521609496625161, 0.20136540080403034, 0.02265179219836082],
    },
    dense: &[
        &[-8.428938276109013, 0.0, 0.0, 0.0, 0.0, 0.5667149535193777, -3.0689499459498917, 2.38466765651207, 2.117034582445028, -0.871391583777973, 2.2404374302607883, 0.6315787787694688, -0.08899033645133331, 18.148505520854727, -9.194632392478356, -4.436036387594894],
        &[10.427508642579134, 0.0, 0.0, 0.0, 0.0, 242.28349177525817, 165.20045171727028, -374.5467547226902, -22.113666853125306, 7.733432668472264, -30.674084731089398, -9.332130526430229, 15.697238121770845, -31.139403219565178, -9.35292435884448, 35.81684148639408],
        &[19.985053242002433, 0.0, 0.0, 0.0, 0.0, -387.0373087493518, -189.17813819516758, 527.8081592054236, -11.57390253995963, 6.8812326946963, -1.0006050966910838, 0.7777137798053443, -2.778205752353508, -60.19669523126412, 84.32040550667716, 11.99229113618279],
        &[-25.69393346270375, 0.0, 0.0, 0.0, 0.0, -154.18974869023643, -231.5293791760455, 357.6391179106141, 93.40532418362432, -37.45832313645163, 104.0996495089623, 29.8402934266605, -43.53345659001114, 96.32455395918828, -39.17726167561544, -149.72683625798564],
    ],
    controller: ControllerConstants { exponent: 0.125, beta: 0.0, fac_min: 1.0 / 6.0, fac_max: 3.0 },
};

#[cfg(test)]
mod tests {
    use super::*;

    /// The simplifying conditions every tableau satisfies: `Σ_j a_sj = c_s` for every stage,
    /// `Σ b = 1`, and error weights summing to 0 (both estimates vanish on constant derivatives).
    #[test]
    fn tableaux_are_consistent() {
        for tab in [&DOPRI5, &DOP853] {
            assert_eq!(tab.a.len(), tab.stages(), "{}", tab.name);
            for (s, row) in tab.a.iter().enumerate() {
                assert!(row.len() <= s, "{} row {s} is not strictly lower", tab.name);
                let sum: f64 = row.iter().sum();
                assert!(
                    (sum - tab.c[s]).abs() < 1e-12,
                    "{} row {s}: {sum}",
                    tab.name
                );
            }
            assert_eq!(tab.c[tab.fsal], 1.0);
            let weights: Vec<&[f64]> = match tab.error {
                ErrorEstimate::Embedded(e) => vec![e],
                ErrorEstimate::Blended { e5, e3 } => vec![e5, e3],
            };
            for e in weights {
                assert!(e.iter().sum::<f64>().abs() < 1e-12, "{}", tab.name);
            }
        }
    }
}
