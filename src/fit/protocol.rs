//! Protocols (being written).
pub struct PaperProtocol;
pub struct Summary;
pub fn fit_paper_protocol() {}
pub fn fit_pooled() {}
pub fn summarize() {}
