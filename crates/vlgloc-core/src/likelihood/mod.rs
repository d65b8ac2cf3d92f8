//! The paper's likelihoods, each equation once:
//! - [`vision`]: S(x) = Σ_i |L_i ∩ L̄_i(x)| and p(Z|x) = σ(α(S(x) − μ_S));
//! - [`extent`]: where in the image each label was seen, E(x) from the rays' agreement with
//!   the reported extents, fused as σ(α(S + E/D − μ)) when the detections carry extents;
//! - [`scan`]: the likelihood-field model p(Z_s|x) on the occupancy grid;
//! - [`fusion`]: log p = log p(Z|x) + (1/λ)·log p(Z_s|x);
//! - [`objective`]: which of them a query maximises (vision, scan or fused). "Mode" is
//!   kept for a peak of the distribution (`mcl::modes`).

pub mod extent;
pub mod fusion;
pub mod objective;
pub mod scan;
pub mod vision;

pub use objective::Objective;
