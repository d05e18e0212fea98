//! What many fits make: the paper's per-sensor protocol, summaries and pooled fits
//! ([`protocol`]), batches of manifests and their JSON document ([`batch`]), Table I ([`table`]),
//! the comparison of dissipation laws ([`compare`]), profile likelihoods ([`profile`](mod@profile))
//! the paper's D/Δ maps ([`scan`], with the files it writes: [`scan_files`]) and the planning
//! of an experiment before it is recorded ([`design`]). The model document, `docs/model.md`,
//! describes them: §11 (protocol, Table I, scans), §13 (comparison), §7 "Profile likelihood",
//! §14 (design).

pub mod batch;
pub mod compare;
pub mod design;
pub mod profile;
pub mod protocol;
pub mod record;
pub mod results;
pub mod scan;
pub mod scan_files;
pub mod table;

pub use profile::{profile, ParameterProfile, ProfilePoint, ProfileReport, ProfileSettings};
pub use protocol::{fit_paper_protocol, fit_pooled, summarize, PaperProtocol, Summary};
