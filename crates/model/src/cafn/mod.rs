//! CAFN, the complementarity-aware fusion network of paper §III-B.
//!
//! Two symmetric ResNet backbones (RGB, depth) give {Fⁱ_RGB}, {Fⁱ_Depth}, i = 1…5 (stem and the
//! four stages, last two dilated). Level i's [`CaFusionGate`] computes the attention maps of
//! §III-B and a fused map; the levels are cascaded, each with a deep-supervision head, and the
//! level-5 fused map feeds the final material head.
//!
//! The paper leaves three things open; each is a config enum, the default is our interpretation:
//! * what `f = I ⊙ F` means below the input resolution — [`GateInput`] (default: f = F);
//! * what a gate outputs — [`FusionOutput`] (default: α-weighted correlative + modality-specific);
//! * how level i's output reaches level i+1 — [`Cascade`] (default: resampled, 1×1-projected
//!   residual, the "cross-modal residual connections" of Wu et al. 2022).
//!
//! Channel alignment is automatic: both backbones share depth and width, so Fⁱ_RGB and Fⁱ_Depth
//! have the same Cᵢ×Hᵢ×Wᵢ, and the residual projections map Cᵢ₋₁ to Cᵢ.

mod cascade;
mod gate;
mod network;

pub use cascade::{Cascade, CrossModalResidual};
pub use gate::{CaFusionGate, CaFusionGateConfig, FusionOutput, GateOutput};
pub use network::{CaFusionConfig, Cafn, CafnConfig, CafnOutput, GateInput};
