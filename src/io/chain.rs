//! The chain an experiment describes: material, length, radius, wall and impact — and, for any
//! crystal, its pattern, striker, wall contact and static load.
//!
//! [`ChainSpec`] is what a manifest says about the set-up (the model document, `docs/model.md`,
//! "Chain, striker, wall"): `beads` identical beads plus a striker (bead 0) of the same
//! material, all touching at rest, and optionally a rigid wall after bead N. It is held by an
//! experiment (`io::Experiment`), a synthesis spec (`io::synth::SynthSpec`) and a truth file
//! (`io::synth::Truth`). [`Crystal`] is what a manifest adds to it (`docs/model.md`,
//! "Crystals: patterns, strikers, walls, static load"): `pattern`, `[materials.NAME]`,
//! `[striker]`, a `[wall]` table, `precompression_n` and `tilt_deg`; its default is the uniform
//! chain. [`Crystal::scene`] (and [`ChainSpec::scene`] for the uniform chain) is the one place
//! where such a description becomes a [`Scene`] to simulate.
//!
//! The manifest tables of a crystal are read here too (`materials_tables`, `pattern`,
//! `striker_table`, `wall_table`, `static_load`), on the `Table` reader of `io/table.rs`.

use super::error::{LoadError, LoadErrorKind};
use super::suggest::did_you_mean;
use super::table::Table;
use crate::chain::material::{Material, MaterialError, PAPER_RADIUS_MM, PRESET_NAMES};
use crate::chain::scene::{Bead, Scene, Support, WallContact, WallMaterial};
use serde::{Deserialize, Serialize};

/// A uniform chain and its impact, as a manifest gives them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChainSpec {
    /// The chain's material (the striker's too); with a [`Crystal`] pattern, bead 1's.
    pub material: Material,
    /// N, the chain without the striker.
    pub beads: usize,
    /// Bead radius (mm).
    pub radius_mm: f64,
    /// Rigid wall after bead N.
    pub wall: bool,
    /// Striker speed (m/s).
    pub impact_velocity_m_s: f64,
}

impl ChainSpec {
    /// A chain with the manifest defaults: radius 2.38 mm and a wall.
    pub fn new(material: Material, beads: usize, impact_velocity_m_s: f64) -> Self {
        ChainSpec {
            material,
            beads,
            radius_mm: PAPER_RADIUS_MM,
            wall: true,
            impact_velocity_m_s,
        }
    }

    /// The scene to simulate: `beads` identical beads and a striker of the same material.
    pub fn scene(&self) -> Scene {
        Scene::uniform(
            self.material.clone(),
            self.beads,
            self.radius_mm,
            self.wall,
            self.impact_velocity_m_s,
        )
    }
}

/// A striker unlike the chain's bead 1 (`[striker]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Striker {
    /// Its material; its mass follows the material's density at `radius_mm`.
    pub material: Material,
    /// Its radius (mm).
    pub radius_mm: f64,
}

/// What a manifest adds to a [`ChainSpec`] for any crystal; the default is the uniform chain
/// (every key absent).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Crystal {
    /// The cell repeated along the chain, bead 1 first (`pattern`; empty: every bead of the
    /// chain's material). Its first material is the [`ChainSpec`]'s.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub pattern: Vec<Material>,
    /// The striker (`[striker]`; `None`: a bead like bead 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub striker: Option<Striker>,
    /// The wall's contact law (`[wall]`; default the paper's, bead N's bead–bead stiffness)
    /// and the static load (`precompression_n`, `tilt_deg`; default none).
    #[serde(flatten)]
    pub support: Support,
}

impl Crystal {
    /// Whether this is the uniform chain (every key at its default).
    pub fn is_uniform(&self) -> bool {
        *self == Crystal::default()
    }

    /// The scene to simulate: the chain's beads take the pattern in turn (bead n the
    /// `(n − 1) mod len`-th material), all of the chain's radius; the striker, the wall contact
    /// and the static load as given. The uniform crystal gives exactly [`ChainSpec::scene`].
    pub fn scene(&self, chain: &ChainSpec) -> Scene {
        if self.is_uniform() {
            return chain.scene();
        }
        let bead = |m: &Material| Bead {
            material: m.clone(),
            radius_mm: chain.radius_mm,
        };
        let cell: Vec<Bead> = if self.pattern.is_empty() {
            vec![bead(&chain.material)]
        } else {
            self.pattern.iter().map(bead).collect()
        };
        let striker = match &self.striker {
            Some(s) => Bead {
                material: s.material.clone(),
                radius_mm: s.radius_mm,
            },
            None => cell[0].clone(),
        };
        let scene = Scene::periodic(
            striker,
            &cell,
            chain.beads,
            chain.wall,
            chain.impact_velocity_m_s,
        );
        Scene {
            support: self.support.clone(),
            ..scene
        }
    }
}

/// Keys allowed in a `[striker]` table.
pub const STRIKER_KEYS: &[&str] = &[
    "material",
    "name",
    "mass_g",
    "young_gpa",
    "poisson",
    "reference_radius_mm",
    "radius_mm",
];

/// Keys allowed in a `[wall]` table.
pub const WALL_KEYS: &[&str] = &["material", "name", "young_gpa", "poisson", "rigid"];

/// Keys of a custom material (`[material]`, `[materials.NAME]`, and in `[striker]`).
pub const MATERIAL_KEYS: &[&str] = &[
    "name",
    "mass_g",
    "young_gpa",
    "poisson",
    "reference_radius_mm",
];

/// What `[striker]` says, before bead 1's material and the chain's radius fill the gaps.
#[derive(Debug, Clone, PartialEq)]
pub struct StrikerSpec {
    /// `material = NAME` or the custom keys (`None`: bead 1's material).
    pub material: Option<Material>,
    /// `radius_mm` (`None`: the chain's radius).
    pub radius_mm: Option<f64>,
}

/// The material called `name` in a manifest: a `[materials.NAME]` table (exact name) before a
/// preset (case-insensitive).
pub fn named_material(name: &str, materials: &[(String, Material)]) -> Option<Material> {
    materials
        .iter()
        .find(|(n, _)| n == name)
        .map(|(_, m)| m.clone())
        .or_else(|| Material::preset(name).ok())
}

/// `key` = `name` names no material: an error with the closest preset or `[materials]` name.
fn unknown_material(
    t: &Table,
    key: &str,
    name: &str,
    materials: &[(String, Material)],
) -> LoadError {
    let mut names: Vec<&str> = PRESET_NAMES.to_vec();
    names.extend(materials.iter().map(|(n, _)| n.as_str()));
    let hint = did_you_mean(name, &names)
        .map(|s| format!(" (did you mean {s:?}?)"))
        .unwrap_or_default();
    t.error(
        key,
        LoadErrorKind::InvalidValue {
            key: t.qualified(key),
            value: format!("{name:?}{hint}"),
            expected: "a preset (steel, ptfe, brass) or the NAME of a [materials.NAME] table",
        },
    )
}

/// The values of a custom material in `t` (whose keys are checked by the caller); `name`
/// defaults to `default_name`.
pub(super) fn material_values(t: &Table, default_name: &str) -> Result<Material, LoadError> {
    let name = t
        .string("name", "a non-empty name string")?
        .unwrap_or(default_name)
        .to_string();
    let mass_g = t.required_number(
        "mass_g",
        "the mass (g) of one bead of radius 2.38 mm, a number",
    )?;
    let young_gpa = t.required_number("young_gpa", "Young's modulus (GPa), a number")?;
    let poisson = t.required_number("poisson", "the Poisson ratio, a number in (-1, 0.5)")?;
    let reference_radius_mm = t
        .number("reference_radius_mm", "a number (mm)")?
        .unwrap_or(PAPER_RADIUS_MM);
    let m = Material {
        name,
        mass_g,
        young_gpa,
        poisson,
        reference_radius_mm,
    };
    match m.validate() {
        Ok(()) => Ok(m),
        Err(MaterialError::NotPhysical {
            field,
            value,
            expected,
            ..
        }) => Err(t.not_physical(field, value.to_string(), expected)),
        Err(e @ MaterialError::UnknownPreset { .. }) => Err(t.whole(LoadErrorKind::InvalidValue {
            key: "material".into(),
            value: e.to_string(),
            expected: "a physical material",
        })),
    }
}

/// The `[materials.NAME]` tables, in file order: (NAME, material named `name` or NAME).
pub(super) fn materials_tables(top: &Table) -> Result<Vec<(String, Material)>, LoadError> {
    const EXPECTED: &str = "[materials.NAME] tables (mass_g, young_gpa, poisson)";
    let Some(t) = top.subtable("materials", EXPECTED)? else {
        return Ok(Vec::new());
    };
    let mut out = Vec::new();
    for (name, v) in t.entries() {
        let toml::Value::Table(m) = v else {
            return Err(t.wrong_type(name, v, EXPECTED));
        };
        let m = t.nested(name, m);
        m.check_keys(MATERIAL_KEYS, &[])?;
        out.push((name.clone(), material_values(&m, name)?));
    }
    Ok(out)
}

/// `pattern = ["steel", "brass"]`: the names as written (each resolved, or an error).
pub(super) fn pattern(
    top: &Table,
    materials: &[(String, Material)],
) -> Result<Option<Vec<String>>, LoadError> {
    const EXPECTED: &str = "a non-empty array of material names (presets or [materials.NAME])";
    let items = match top.get("pattern") {
        None => return Ok(None),
        Some(toml::Value::Array(a)) if !a.is_empty() => a,
        Some(v) => return Err(top.wrong_type("pattern", v, EXPECTED)),
    };
    let mut names = Vec::with_capacity(items.len());
    for v in items {
        let toml::Value::String(name) = v else {
            return Err(top.wrong_type("pattern", v, EXPECTED));
        };
        if named_material(name, materials).is_none() {
            return Err(unknown_material(top, "pattern", name, materials));
        }
        names.push(name.clone());
    }
    Ok(Some(names))
}

/// The `[striker]` table.
pub(super) fn striker_table(
    t: &Table,
    materials: &[(String, Material)],
) -> Result<StrikerSpec, LoadError> {
    t.check_keys(STRIKER_KEYS, &[])?;
    let radius_mm = t.number("radius_mm", "the striker's radius, a number (mm)")?;
    if let Some(r) = radius_mm {
        if !(r.is_finite() && r > 0.0) {
            return Err(t.not_physical("radius_mm", r.to_string(), "a finite radius > 0 mm"));
        }
    }
    let custom = MATERIAL_KEYS.iter().find(|k| t.get(k).is_some());
    let material = match (t.string("material", "a material name")?, custom) {
        (Some(_), Some(k)) => return Err(t.invalid_value(
            "material",
            format!("given with `{k}`"),
            "either `material = NAME` or a custom material (mass_g, young_gpa, poisson), not both",
        )),
        (Some(name), None) => Some(
            named_material(name, materials)
                .ok_or_else(|| unknown_material(t, "material", name, materials))?,
        ),
        (None, Some(_)) => Some(material_values(t, "striker")?),
        (None, None) => None,
    };
    Ok(StrikerSpec {
        material,
        radius_mm,
    })
}

/// The `[wall]` table: `material = NAME`, a custom `young_gpa` and `poisson` (optional
/// `name`), or `rigid = true`.
pub(super) fn wall_table(
    t: &Table,
    materials: &[(String, Material)],
) -> Result<WallContact, LoadError> {
    t.check_keys(WALL_KEYS, &[])?;
    const EXPECTED: &str = "one of `material = NAME`, `young_gpa` and `poisson`, or `rigid = true`";
    let rigid = t.boolean("rigid", "true or false")?.unwrap_or(false);
    let elastic = ["material", "name", "young_gpa", "poisson"]
        .into_iter()
        .find(|k| t.get(k).is_some());
    if rigid {
        return match elastic {
            Some(k) => Err(t.invalid_value(k, "given with `rigid = true`".into(), EXPECTED)),
            None => Ok(WallContact::Rigid),
        };
    }
    if let Some(name) = t.string("material", "a material name")? {
        if let Some(k) = ["name", "young_gpa", "poisson"]
            .into_iter()
            .find(|k| t.get(k).is_some())
        {
            return Err(t.invalid_value("material", format!("given with `{k}`"), EXPECTED));
        }
        let m = named_material(name, materials)
            .ok_or_else(|| unknown_material(t, "material", name, materials))?;
        return Ok(WallContact::Flat(WallMaterial::from(&m)));
    }
    if elastic.is_none() {
        return Err(t.missing("material", EXPECTED));
    }
    let name = t
        .string("name", "a non-empty name string")?
        .unwrap_or("wall");
    let young_gpa = t.required_number("young_gpa", "the wall's Young's modulus (GPa), a number")?;
    if !(young_gpa.is_finite() && young_gpa > 0.0) {
        return Err(t.not_physical(
            "young_gpa",
            young_gpa.to_string(),
            "a finite modulus > 0 GPa",
        ));
    }
    let poisson =
        t.required_number("poisson", "the wall's Poisson ratio, a number in (-1, 0.5)")?;
    if !(poisson.is_finite() && poisson > -1.0 && poisson < 0.5) {
        return Err(t.not_physical("poisson", poisson.to_string(), "a ratio in (-1, 0.5)"));
    }
    Ok(WallContact::Flat(WallMaterial {
        name: name.to_string(),
        young_gpa,
        poisson,
    }))
}

/// `precompression_n` (≥ 0 N) and `tilt_deg` (in [0, 90)); either > 0 needs a wall.
pub(super) fn static_load(
    top: &Table,
    wall: bool,
) -> Result<(Option<f64>, Option<f64>), LoadError> {
    let f0 = top.number("precompression_n", "a static force, a number (N)")?;
    if let Some(f) = f0 {
        if !(f.is_finite() && f >= 0.0) {
            return Err(top.not_physical(
                "precompression_n",
                f.to_string(),
                "a finite force >= 0 N",
            ));
        }
    }
    let tilt = top.number("tilt_deg", "the guide's tilt, a number (degrees)")?;
    if let Some(a) = tilt {
        if !(a.is_finite() && (0.0..90.0).contains(&a)) {
            return Err(top.not_physical("tilt_deg", a.to_string(), "an angle in [0, 90) degrees"));
        }
    }
    for (key, v) in [("precompression_n", f0), ("tilt_deg", tilt)] {
        if !wall && v.is_some_and(|x| x > 0.0) {
            return Err(top.not_physical(
                key,
                v.unwrap_or(0.0).to_string(),
                "0 without a wall (a static load needs the wall to hold the chain)",
            ));
        }
    }
    Ok((f0, tilt))
}
