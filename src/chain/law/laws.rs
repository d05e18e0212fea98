//! The dissipation laws by name ([`Law`]): the four laws the chain can carry, as the command
//! line, manifests and JSON name them.

use serde::{Deserialize, Serialize};

/// A dissipation law (`--law NAME`; default `laplacian`, the paper's).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Law {
    /// The paper's Eq. (1): a power of the velocity Laplacian, θ = (α, γ).
    #[default]
    Laplacian,
    /// A power law of each contact's compression rate, equal and opposite on its two beads,
    /// θ = (α, γ).
    Contact,
    /// Linear dashpots between touching neighbours (α = 1), θ = (γ).
    Dashpot,
    /// Viscoelastic Hertz contacts (Kuwabara–Kono), θ = (τ in µs).
    KuwabaraKono,
}

impl Law {
    /// Every law, in the order of the documentation.
    pub const ALL: [Law; 4] = [
        Law::Laplacian,
        Law::Contact,
        Law::Dashpot,
        Law::KuwabaraKono,
    ];

    /// The law's name as the CLI, manifests and JSON spell it.
    pub const fn name(&self) -> &'static str {
        match self {
            Law::Laplacian => "laplacian",
            Law::Contact => "contact",
            Law::Dashpot => "dashpot",
            Law::KuwabaraKono => "kuwabara-kono",
        }
    }

    /// The law of a name (as [`Law::name`] spells it; case-insensitive).
    pub fn from_name(name: &str) -> Option<Law> {
        Law::ALL
            .into_iter()
            .find(|l| l.name().eq_ignore_ascii_case(name))
    }
}

impl std::fmt::Display for Law {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}
