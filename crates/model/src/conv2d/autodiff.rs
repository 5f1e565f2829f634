//! Autodiff of [`Conv2dBackend::conv2d_own_grad`] and its biased twin: the three gradients of
//! Burn's `conv2d` node, with input and weight gradients delegated to the inner backend's
//! [`Conv2dBackend::conv2d_own_input_grad`] and [`Conv2dBackend::conv2d_own_weight_grad`].

use burn::backend::Autodiff;
use burn::backend::autodiff::NodeId;
use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::ops::{ConvOptions, ModuleOps};
use burn::backend::tensor::FloatTensor;

use super::extension::Conv2dBackend;

#[derive(Debug)]
struct WithBias;
#[derive(Debug)]
struct NoBias;

/// The data and weight gradients, shared by both nodes.
fn register_x_and_weight<B: Conv2dBackend>(
    grads: &mut Gradients,
    [node_x, node_weight]: [Option<NodeId>; 2],
    (x, weight, grad): (FloatTensor<B>, FloatTensor<B>, FloatTensor<B>),
    options: ConvOptions<2>,
) {
    if let Some(id) = node_x {
        let dx = B::conv2d_own_input_grad(x.clone(), weight.clone(), grad.clone(), options.clone());
        grads.register::<B>(id, dx);
    }
    if let Some(id) = node_weight {
        grads.register::<B>(id, B::conv2d_own_weight_grad(x, weight, grad, options));
    }
}

impl<B: Conv2dBackend> Backward<B, 3> for WithBias {
    /// Checkpointed input, weight and bias, and the options.
    type State = (NodeId, NodeId, NodeId, ConvOptions<2>);

    fn backward(self, ops: Ops<Self::State, 3>, grads: &mut Gradients, checkpointer: &mut Checkpointer) {
        let [node_x, node_weight, node_bias] = ops.parents;
        let grad = grads.consume::<B>(&ops.node);
        let (x_state, weight_state, bias_state, options) = ops.state;
        let x = checkpointer.retrieve_node_output::<FloatTensor<B>>(x_state);
        let weight = checkpointer.retrieve_node_output::<FloatTensor<B>>(weight_state);
        if let Some(node) = node_bias {
            let bias = checkpointer.retrieve_node_output::<FloatTensor<B>>(bias_state);
            grads.register::<B>(node.id, B::conv2d_bias_backward(x.clone(), bias, grad.clone()));
        }
        register_x_and_weight::<B>(
            grads,
            [node_x.map(|n| n.id), node_weight.map(|n| n.id)],
            (x, weight, grad),
            options,
        );
    }
}

impl<B: Conv2dBackend> Backward<B, 2> for NoBias {
    /// Checkpointed input and weight, and the options.
    type State = (NodeId, NodeId, ConvOptions<2>);

    fn backward(self, ops: Ops<Self::State, 2>, grads: &mut Gradients, checkpointer: &mut Checkpointer) {
        let grad = grads.consume::<B>(&ops.node);
        let (x_state, weight_state, options) = ops.state;
        let x = checkpointer.retrieve_node_output::<FloatTensor<B>>(x_state);
        let weight = checkpointer.retrieve_node_output::<FloatTensor<B>>(weight_state);
        let [node_x, node_weight] = ops.parents;
        register_x_and_weight::<B>(
            grads,
            [node_x.map(|n| n.id), node_weight.map(|n| n.id)],
            (x, weight, grad),
            options,
        );
    }
}

impl<B: Conv2dBackend, C: CheckpointStrategy> Conv2dBackend for Autodiff<B, C> {
    fn conv2d_own_grad(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        options: ConvOptions<2>,
    ) -> FloatTensor<Self> {
        match NoBias.prepare::<C>([x.node(), weight.node()]).compute_bound().stateful() {
            OpsKind::Tracked(mut prep) => {
                let state = (prep.checkpoint(&x), prep.checkpoint(&weight), options.clone());
                prep.finish(state, B::conv2d_own_grad(x.into_primitive(), weight.into_primitive(), options))
            }
            OpsKind::UnTracked(prep) => {
                prep.finish(B::conv2d_own_grad(x.into_primitive(), weight.into_primitive(), options))
            }
        }
    }

    fn conv2d_bias_own_grad(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        bias: FloatTensor<Self>,
        options: ConvOptions<2>,
    ) -> FloatTensor<Self> {
        match WithBias.prepare::<C>([x.node(), weight.node(), bias.node()]).compute_bound().stateful() {
            OpsKind::Tracked(mut prep) => {
                let state =
                    (prep.checkpoint(&x), prep.checkpoint(&weight), prep.checkpoint(&bias), options.clone());
                let out = B::conv2d_bias_own_grad(
                    x.into_primitive(),
                    weight.into_primitive(),
                    bias.into_primitive(),
                    options,
                );
                prep.finish(state, out)
            }
            OpsKind::UnTracked(prep) => prep.finish(B::conv2d_bias_own_grad(
                x.into_primitive(),
                weight.into_primitive(),
                bias.into_primitive(),
                options,
            )),
        }
    }

    fn conv2d_own_weight_grad(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        output_grad: FloatTensor<Self>,
        options: ConvOptions<2>,
    ) -> FloatTensor<Self> {
        // Second-order use (a gradient of a gradient) takes Burn's differentiable rule.
        <Self as ModuleOps<Self>>::conv2d_weight_backward(x, weight, output_grad, options)
    }

    fn conv2d_own_input_grad(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        output_grad: FloatTensor<Self>,
        options: ConvOptions<2>,
    ) -> FloatTensor<Self> {
        <Self as ModuleOps<Self>>::conv2d_x_backward(x, weight, output_grad, options)
    }
}
