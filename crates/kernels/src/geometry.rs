//! The shape of one 2-D convolution (groups = 1), shared by its kernels.

/// Geometry of one convolution (groups = 1), in the input's `[N, C, H, W]` layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConvGeometry {
    /// Batch size.
    pub batch: usize,
    /// Input channels.
    pub channels_in: usize,
    /// Output channels.
    pub channels_out: usize,
    /// Input height and width.
    pub input: [usize; 2],
    /// Output height and width.
    pub output: [usize; 2],
    /// Kernel height and width.
    pub kernel: [usize; 2],
    /// Stride along height and width.
    pub stride: [usize; 2],
    /// Padding before the first row and column (the end padding only changes the output size).
    pub padding: [usize; 2],
    /// Dilation along height and width.
    pub dilation: [usize; 2],
}

impl ConvGeometry {
    /// Rows of the im2col matrix: `C_in · k_h · k_w`.
    pub fn taps(&self) -> usize {
        self.channels_in * self.kernel[0] * self.kernel[1]
    }

    /// Output pixels per image.
    pub fn pixels(&self) -> usize {
        self.output[0] * self.output[1]
    }

    /// A 1×1, stride-1, unpadded convolution: the image itself is its im2col matrix.
    pub fn is_pointwise(&self) -> bool {
        self.kernel == [1, 1] && self.stride == [1, 1] && self.padding == [0, 0] && self.output == self.input
    }

    /// Elements of one input image, `C_in·H·W`.
    pub fn image_in(&self) -> usize {
        self.channels_in * self.input[0] * self.input[1]
    }

    /// Elements of one output image, `C_out·H_o·W_o`.
    pub fn image_out(&self) -> usize {
        self.channels_out * self.pixels()
    }
}
