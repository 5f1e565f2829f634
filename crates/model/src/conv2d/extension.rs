//! The backend extension that carries the convolution: on flex, forward, input gradient and
//! weight gradient are the im2col + GEMM kernels of `matmap-kernels`, one GEMM per image; other
//! dtypes and grouped convolutions take Burn's own rules. The autodiff half is in
//! [`super::autodiff`].

use burn::backend::ops::{ConvOptions, ModuleOps};
use burn::backend::tensor::FloatTensor;
use burn::backend::{Backend, Flex, TensorMetadata, backend_extension};
use burn::tensor::{DType, Shape, TensorData};
use matmap_kernels::{ConvGeometry, conv2d_forward, conv2d_input_grad, conv2d_weight_grad};

/// A 2-D convolution whose three passes the backend may compute its own way.
#[backend_extension(Flex, Autodiff)]
pub trait Conv2dBackend: Backend {
    /// `conv2d(x, weight)` as [`ModuleOps::conv2d`] without a bias.
    fn conv2d_own_grad(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        options: ConvOptions<2>,
    ) -> FloatTensor<Self>;

    /// `conv2d(x, weight) + bias`. (A separate method: the extension macro does not unwrap an
    /// `Option` of tensors on the way in.)
    fn conv2d_bias_own_grad(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        bias: FloatTensor<Self>,
        options: ConvOptions<2>,
    ) -> FloatTensor<Self>;

    /// `∂L/∂x` from the input (for its shape), the weight and the output gradient.
    fn conv2d_own_input_grad(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        output_grad: FloatTensor<Self>,
        options: ConvOptions<2>,
    ) -> FloatTensor<Self>;

    /// `∂L/∂weight` from the input and the output gradient (`weight` gives shape and dtype).
    fn conv2d_own_weight_grad(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        output_grad: FloatTensor<Self>,
        options: ConvOptions<2>,
    ) -> FloatTensor<Self>;
}

/// The kernels' geometry, or `None` where Burn's own rule applies (grouped convolutions, dtypes
/// other than f32).
fn geometry(
    x: &FloatTensor<Flex>,
    weight: &FloatTensor<Flex>,
    options: &ConvOptions<2>,
) -> Option<ConvGeometry> {
    if options.groups != 1 || x.dtype() != DType::F32 || weight.dtype() != DType::F32 {
        return None;
    }
    let [batch, channels_in, h, w] = x.shape().dims();
    let [channels_out, _, kh, kw] = weight.shape().dims();
    let out = |size: usize, d: usize| {
        let (begin, end) = options.padding[d];
        let span = options.dilation[d] * ([kh, kw][d] - 1) + 1;
        (size + begin + end).checked_sub(span).map(|s| s / options.stride[d] + 1)
    };
    Some(ConvGeometry {
        batch,
        channels_in,
        channels_out,
        input: [h, w],
        output: [out(h, 0)?, out(w, 1)?],
        kernel: [kh, kw],
        stride: options.stride,
        padding: options.padding_begin(),
        dilation: options.dilation,
    })
}

/// `f` on the contiguous f32 storage of `tensors`.
fn with_slices<R>(tensors: &[&FloatTensor<Flex>], f: impl FnOnce(&[&[f32]]) -> R) -> R {
    let owned: Vec<FloatTensor<Flex>> = tensors.iter().map(|t| t.to_contiguous()).collect();
    let slices: Vec<&[f32]> = owned
        .iter()
        .map(|t| t.as_slice::<f32>().expect("a contiguous f32 tensor has an f32 slice"))
        .collect();
    f(&slices)
}

fn tensor(values: Vec<f32>, shape: Shape) -> FloatTensor<Flex> {
    burn::backend::flex::FlexTensor::from_data(TensorData::new(values, shape))
}

fn forward(
    x: FloatTensor<Flex>,
    weight: FloatTensor<Flex>,
    bias: Option<FloatTensor<Flex>>,
    options: ConvOptions<2>,
) -> FloatTensor<Flex> {
    let Some(g) =
        geometry(&x, &weight, &options).filter(|_| bias.as_ref().is_none_or(|b| b.dtype() == DType::F32))
    else {
        return <Flex as ModuleOps<Flex>>::conv2d(x, weight, bias, options);
    };
    let shape = Shape::new([g.batch, g.channels_out, g.output[0], g.output[1]]);
    let y = match &bias {
        Some(b) => with_slices(&[&x, &weight, b], |s| conv2d_forward(s[0], s[1], Some(s[2]), &g)),
        None => with_slices(&[&x, &weight], |s| conv2d_forward(s[0], s[1], None, &g)),
    };
    tensor(y, shape)
}

impl Conv2dBackend for Flex {
    fn conv2d_own_grad(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        options: ConvOptions<2>,
    ) -> FloatTensor<Self> {
        forward(x, weight, None, options)
    }

    fn conv2d_bias_own_grad(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        bias: FloatTensor<Self>,
        options: ConvOptions<2>,
    ) -> FloatTensor<Self> {
        forward(x, weight, Some(bias), options)
    }

    fn conv2d_own_input_grad(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        output_grad: FloatTensor<Self>,
        options: ConvOptions<2>,
    ) -> FloatTensor<Self> {
        match geometry(&x, &weight, &options).filter(|_| output_grad.dtype() == DType::F32) {
            Some(g) => tensor(
                with_slices(&[&weight, &output_grad], |s| conv2d_input_grad(s[0], s[1], &g)),
                x.shape(),
            ),
            None => <Flex as ModuleOps<Flex>>::conv2d_x_backward(x, weight, output_grad, options),
        }
    }

    fn conv2d_own_weight_grad(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        output_grad: FloatTensor<Self>,
        options: ConvOptions<2>,
    ) -> FloatTensor<Self> {
        match geometry(&x, &weight, &options).filter(|_| output_grad.dtype() == DType::F32) {
            Some(g) => tensor(
                with_slices(&[&x, &output_grad], |s| conv2d_weight_grad(s[0], s[1], &g)),
                weight.shape(),
            ),
            None => <Flex as ModuleOps<Flex>>::conv2d_weight_backward(x, weight, output_grad, options),
        }
    }
}
