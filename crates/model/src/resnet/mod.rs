//! ResNet-18/34/50/101 backbones in torchvision's layout with the paper's changes (§III-B), and
//! torchvision weight import.

mod block;
pub mod fuse;
mod import;
mod net;

pub use block::{BasicBlock, Block, BlockConfig, Bottleneck, Downsample};
pub use import::{ImportReport, torchvision_key};
pub use net::{ResNet, ResNetConfig, ResNetDepth, ResNetFeatures};
