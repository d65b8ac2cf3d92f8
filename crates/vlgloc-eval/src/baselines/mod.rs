//! The scan-only baselines the paper compares against: CBGL ([`cbgl`], Filotheou et al.,
//! IROS 2024) and its point-to-line ICP refinement ([`icp`]).

pub mod cbgl;
pub mod icp;
