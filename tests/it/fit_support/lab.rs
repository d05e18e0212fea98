//! Lab-like synthetic recordings for the nuisance tests: what `granfit::io::synth` makes (gains,
//! baselines, trigger offset) plus what it does not yet (a stated velocity different from the
//! simulated one, the piezo's RC high-pass, AR(1) noise), built here independently: the chain
//! is synthesised at the *true* velocity on the file's 0.2 µs grid, filtered with
//! `signal::highpass` from the file's t = 0, and the experiment states other values.
#![allow(dead_code)]

use granfit::chain::material::Material;
use granfit::io::calibration::SensorCalibration;
use granfit::io::synth::{synthesize, SynthSettings, SynthSpec, Truth};
use granfit::io::Experiment;
use granfit::signal::highpass::filter_in_place;
use granfit::Params;

/// What a lab recording is made of (true values) and what its manifest states.
#[derive(Debug, Clone)]
pub struct Lab {
    pub material: Material,
    pub params: Params,
    /// The stated impact velocity (m/s); the chain is simulated at `v_stated · (1 + velocity_error)`.
    pub v_stated: f64,
    pub velocity_error: f64,
    /// The stated velocity sd, relative to `v_stated` (`None`: not stated).
    pub velocity_sd_rel: Option<f64>,
    /// Sd of the true gains N(1, ·) (synth's draw), and the stated gain_sd.
    pub gain_sd: f64,
    pub gain_sd_stated: Option<f64>,
    /// The true RC (µs), the stated one and its stated sd.
    pub rc_true_us: Option<f64>,
    pub rc_stated_us: Option<f64>,
    pub rc_sd_us: Option<f64>,
    /// Trigger offset (µs; t_true = t_file + offset).
    pub trigger_us: f64,
    /// Baseline mean and spread, in noise sds.
    pub baseline_sigmas: (f64, f64),
    /// Noise: marginal sd as a fraction of the largest clean peak, AR(1) coefficient.
    pub noise_frac: f64,
    pub rho: f64,
    /// Sensor beads (default the paper's eight).
    pub sensors: Option<Vec<usize>>,
    /// Whether the simulated chain has its wall (default true; the manifest always states one).
    pub wall: bool,
    /// Synthesis tolerance (default 1e-9).
    pub rtol: f64,
    pub seed: u64,
}

impl Lab {
    /// A clean steel recording at 1.40 m/s with 1 % white noise and nothing else.
    pub fn steel() -> Self {
        Lab {
            material: Material::steel(),
            params: Params::new(1.81, -5.58),
            v_stated: 1.40,
            velocity_error: 0.0,
            velocity_sd_rel: None,
            gain_sd: 0.0,
            gain_sd_stated: None,
            rc_true_us: None,
            rc_stated_us: None,
            rc_sd_us: None,
            trigger_us: 0.0,
            baseline_sigmas: (0.0, 0.0),
            noise_frac: 0.01,
            rho: 0.0,
            sensors: None,
            wall: true,
            rtol: 1e-9,
            seed: 1,
        }
    }

    /// The true impact velocity.
    pub fn v_true(&self) -> f64 {
        self.v_stated * (1.0 + self.velocity_error)
    }

    /// The recording without noise (gains, baselines, trigger, RC applied) and synth's truth.
    pub fn clean(&self) -> (Experiment, Truth) {
        let mut spec = SynthSpec::paper("lab", self.material.clone(), self.v_true());
        if let Some(s) = &self.sensors {
            spec.sensors = s.clone();
        }
        spec.chain.wall = self.wall;
        let (peak, record_us) = self.nominal(&spec);
        let sigma = self.noise_frac.max(1e-12) * peak;
        let settings = SynthSettings {
            noise_frac: 0.0,
            resolution_n: 0.0,
            gain_sd: self.gain_sd,
            baseline_n: self.baseline_sigmas.0 * sigma,
            baseline_sd_n: self.baseline_sigmas.1 * sigma,
            trigger_offset_us: self.trigger_us,
            rtol: self.rtol,
            seed: self.seed,
            record_us: Some(record_us),
            ..Default::default()
        };
        let (mut e, truth) = synthesize(&spec, self.params, &settings).expect("synthesis");
        if let Some(tau) = self.rc_true_us {
            let tr = e.traces.as_mut().unwrap();
            // The filter preserves a constant: the baseline (added after the gain) passes.
            for col in &mut tr.forces {
                filter_in_place(&tr.time_us, tau, col);
            }
        }
        self.state(&mut e);
        (e, truth)
    }

    /// The clean peak and record length of the recording at the *stated* velocity (cached: the
    /// baselines' noise units and the record length of every replicate of one lab).
    fn nominal(&self, spec: &SynthSpec) -> (f64, f64) {
        use std::collections::HashMap;
        use std::sync::{Mutex, OnceLock};
        static CACHE: OnceLock<Mutex<HashMap<String, (f64, f64)>>> = OnceLock::new();
        let key = format!(
            "{:?} {} {:?} {} {:?} {}",
            self.material, self.v_stated, self.params, self.trigger_us, spec.sensors, self.wall
        );
        let cache = CACHE.get_or_init(|| Mutex::new(HashMap::new()));
        if let Some(v) = cache.lock().unwrap().get(&key) {
            return *v;
        }
        let mut nominal = spec.clone();
        nominal.chain.impact_velocity_m_s = self.v_stated;
        let probe = SynthSettings {
            noise_frac: 0.0,
            resolution_n: 0.0,
            trigger_offset_us: self.trigger_us,
            rtol: self.rtol,
            ..Default::default()
        };
        let t = synthesize(&nominal, self.params, &probe)
            .expect("synthesis")
            .1;
        // 5 % longer: a slower true velocity delays the last pulse.
        let record = (t.record_us * 1.05 / 0.2).ceil() * 0.2;
        let v = (t.clean_peak_n, (record * 1e9).round() / 1e9);
        cache.lock().unwrap().insert(key, v);
        v
    }

    /// Writes what the manifest states into `e`.
    pub fn state(&self, e: &mut Experiment) {
        e.chain.impact_velocity_m_s = self.v_stated;
        e.chain.wall = true;
        e.impact_velocity_sd_m_s = self.velocity_sd_rel.map(|r| r * self.v_stated);
        e.calibration = SensorCalibration {
            gain_sd: self.gain_sd_stated,
            rc_us: self.rc_stated_us,
            rc_sd_us: self.rc_sd_us,
            ..Default::default()
        };
    }

    /// The recording with noise (seed `noise_seed`) and the truth.
    pub fn recording(&self, noise_seed: u64) -> (Experiment, Truth) {
        let (clean, truth) = self.clean();
        let sigma = self.noise_frac * truth.clean_peak_n;
        (ar1_noise(&clean, sigma, self.rho, noise_seed), truth)
    }
}

/// `clean` plus AR(1) noise of marginal sd `sigma` and lag-1 correlation `rho`, independent
/// per sensor, started in its stationary distribution ([`super::add_noise`]).
pub fn ar1_noise(clean: &Experiment, sigma: f64, rho: f64, seed: u64) -> Experiment {
    super::add_noise(clean, sigma, rho, seed)
}

/// `(estimate − truth)/sd`.
pub fn z(value: f64, std: Option<f64>, truth: f64) -> f64 {
    (value - truth) / std.expect("a standard error")
}
