//! Runtime backend choice (docs/model.md). Burn 0.22 has no backend type parameter: a [`Device`]
//! picks where tensors run, so the CLI's `--backend` flag only has to pick a device.

use std::fmt;
use std::str::FromStr;

use burn::tensor::Device;
use serde::{Deserialize, Serialize};

use crate::error::{ModelError, Result};

/// The backends `matmap` knows. `Flex` (Burn's im2col + gemm CPU backend) is always compiled;
/// the others only with the Cargo feature of the same name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BackendKind {
    Flex,
    Wgpu,
    Cuda,
    Ndarray,
}

impl BackendKind {
    pub const ALL: [BackendKind; 4] =
        [BackendKind::Flex, BackendKind::Wgpu, BackendKind::Cuda, BackendKind::Ndarray];

    pub fn name(self) -> &'static str {
        match self {
            BackendKind::Flex => "flex",
            BackendKind::Wgpu => "wgpu",
            BackendKind::Cuda => "cuda",
            BackendKind::Ndarray => "ndarray",
        }
    }

    /// Whether this build contains the backend.
    pub fn is_compiled(self) -> bool {
        match self {
            BackendKind::Flex => true,
            BackendKind::Wgpu => cfg!(feature = "wgpu"),
            BackendKind::Cuda => cfg!(feature = "cuda"),
            BackendKind::Ndarray => cfg!(feature = "ndarray"),
        }
    }

    /// The backends compiled into this build, flex first.
    pub fn compiled() -> Vec<BackendKind> {
        Self::ALL.into_iter().filter(|k| k.is_compiled()).collect()
    }

    /// The inference device of this backend; an error naming the compiled ones if it is absent.
    pub fn device(self) -> Result<Device> {
        match self {
            BackendKind::Flex => Ok(Device::flex()),
            #[cfg(feature = "wgpu")]
            BackendKind::Wgpu => Ok(Device::wgpu(burn::tensor::DeviceKind::DefaultDevice)),
            #[cfg(feature = "cuda")]
            BackendKind::Cuda => Ok(Device::cuda(0)),
            #[cfg(feature = "ndarray")]
            #[allow(deprecated)] // kept because the design card names it
            BackendKind::Ndarray => Ok(Device::ndarray()),
            #[allow(unreachable_patterns)]
            other => Err(ModelError::BackendNotCompiled {
                name: other.name().to_string(),
                compiled: Self::compiled().iter().map(|k| k.name()).collect::<Vec<_>>().join(", "),
            }),
        }
    }

    /// The same device with autodiff enabled, for training.
    pub fn autodiff_device(self) -> Result<Device> {
        Ok(self.device()?.autodiff())
    }

    /// `n` autodiff devices for data-parallel training (`matmap train --devices N`): CUDA
    /// devices 0..n, or wgpu's discrete GPUs 0..n; the CPU backends have one device, which
    /// burn-train then drives from `n` worker threads (each takes a slice of every batch).
    pub fn autodiff_devices(self, n: usize) -> Result<Vec<Device>> {
        if n <= 1 {
            return Ok(vec![self.autodiff_device()?]);
        }
        match self {
            #[cfg(feature = "cuda")]
            BackendKind::Cuda => Ok((0..n).map(|i| Device::cuda(i).autodiff()).collect()),
            #[cfg(feature = "wgpu")]
            BackendKind::Wgpu => Ok((0..n)
                .map(|i| Device::wgpu(burn::tensor::DeviceKind::DiscreteGpu(i)).autodiff())
                .collect()),
            _ => {
                let device = self.autodiff_device()?;
                Ok(vec![device; n])
            }
        }
    }
}

impl fmt::Display for BackendKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for BackendKind {
    type Err = ModelError;

    fn from_str(s: &str) -> Result<Self> {
        Self::ALL
            .into_iter()
            .find(|k| k.name().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| ModelError::UnknownBackend(s.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_every_name_and_rejects_others() {
        for kind in BackendKind::ALL {
            assert_eq!(kind.name().parse::<BackendKind>().unwrap(), kind);
        }
        assert_eq!("FLEX".parse::<BackendKind>().unwrap(), BackendKind::Flex);
        assert!(matches!("tpu".parse::<BackendKind>(), Err(ModelError::UnknownBackend(_))));
    }

    #[test]
    fn flex_is_always_compiled_and_absent_backends_error() {
        assert_eq!(BackendKind::compiled()[0], BackendKind::Flex);
        assert!(BackendKind::Flex.device().is_ok());
        for kind in BackendKind::ALL.into_iter().filter(|k| !k.is_compiled()) {
            let err = kind.device().unwrap_err().to_string();
            assert!(err.contains(kind.name()) && err.contains("flex"), "{err}");
        }
    }
}
