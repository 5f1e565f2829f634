//! A dynamic batch axis for an exported ONNX graph (docs/training.md, "ONNX export"): the
//! exporter traces one batch size `n`, so the graph's inputs and outputs say `[n, …]` and every
//! `Reshape` carries a constant shape starting with `n`. This rewrites the first axis of each
//! graph input and output to the symbolic `batch`, and the leading `n` of each constant Reshape
//! shape to `-1` (inferred from the element count: the batch for activations, unchanged for
//! weights, whose element count is fixed). Anything the rewrite cannot vouch for is an error: a
//! Reshape whose shape is not a constant initializer, or whose shape already holds a `-1`.
//! Fields that are not rewritten are copied byte for byte.

use std::collections::HashSet;

use crate::onnx_names::{map_graph, string_field};
use crate::protowire::{Proto, WIRE_LEN, WIRE_VARINT, put_len, put_varint};

const GRAPH_NODE: u64 = 1;
const GRAPH_INITIALIZER: u64 = 5;
const GRAPH_INPUT: u64 = 11;
const GRAPH_OUTPUT: u64 = 12;
const NODE_INPUT: u64 = 1;
const NODE_OP_TYPE: u64 = 4;
const VALUE_NAME: u64 = 1;
const VALUE_TYPE: u64 = 2;
const TYPE_TENSOR: u64 = 1;
const TENSOR_TYPE_SHAPE: u64 = 2;
const SHAPE_DIM: u64 = 1;
const DIM_PARAM: u64 = 2;
const TENSOR_DATA_TYPE: u64 = 2;
const TENSOR_INT64_DATA: u64 = 7;
const TENSOR_NAME: u64 = 8;
const TENSOR_RAW_DATA: u64 = 9;
const INT64: u64 = 7;

/// The symbolic name of the batch axis.
pub const BATCH_AXIS: &str = "batch";

/// `model` (exported with batch `n`) with a dynamic batch axis.
pub fn dynamic_batch(model: &[u8], n: usize) -> Result<Vec<u8>, String> {
    map_graph(model, |g| graph(g, n as i64))
}

/// One field of a message: number, wire type, its whole encoded span, and the payload of a
/// length-delimited field.
type Field<'a> = (u64, u8, &'a [u8], Option<&'a [u8]>);

/// Every field of `message`, in order.
fn fields(message: &[u8]) -> Result<Vec<Field<'_>>, String> {
    let mut r = Proto::new(message);
    let mut out = Vec::new();
    loop {
        let start = r.pos();
        let Some((f, w)) = r.key()? else { break };
        let payload = if w == WIRE_LEN { Some(r.bytes()?) } else { r.skip(w).map(|_| None)? };
        out.push((f, w, &message[start..r.pos()], payload));
    }
    Ok(out)
}

fn graph(g: &[u8], n: i64) -> Result<Vec<u8>, String> {
    let all = fields(g)?;
    // The shape inputs of the Reshape nodes, and the initializers' names.
    let mut shapes: HashSet<String> = HashSet::new();
    let mut initializers: HashSet<String> = HashSet::new();
    for (f, _, _, p) in &all {
        match (*f, p) {
            (GRAPH_NODE, Some(node)) if string_field(node, NODE_OP_TYPE)? == "Reshape" => {
                let inputs: Vec<String> = fields(node)?
                    .into_iter()
                    .filter(|x| x.0 == NODE_INPUT)
                    .filter_map(|x| x.3.map(|p| String::from_utf8_lossy(p).into_owned()))
                    .collect();
                let shape = inputs.get(1).ok_or("a Reshape node has no shape input")?;
                shapes.insert(shape.clone());
            }
            (GRAPH_INITIALIZER, Some(t)) => {
                initializers.insert(string_field(t, TENSOR_NAME)?);
            }
            _ => {}
        }
    }
    if let Some(s) = shapes.iter().find(|s| !initializers.contains(*s)) {
        return Err(format!(
            "Reshape shape `{s}` is computed in the graph, not a constant: the batch cannot be made dynamic"
        ));
    }
    let mut out = Vec::with_capacity(g.len());
    for (f, _, span, p) in all {
        match (f, p) {
            (GRAPH_INITIALIZER, Some(t)) if shapes.contains(&string_field(t, TENSOR_NAME)?) => {
                put_len(&mut out, f, &reshape_shape(t, n)?);
            }
            (GRAPH_INPUT, Some(v)) if !initializers.contains(&string_field(v, VALUE_NAME)?) => {
                put_len(&mut out, f, &value_info(v)?);
            }
            (GRAPH_OUTPUT, Some(v)) => put_len(&mut out, f, &value_info(v)?),
            _ => out.extend_from_slice(span),
        }
    }
    Ok(out)
}

/// A Reshape shape initializer (int64, in `raw_data` or `int64_data`) with a leading `n` as -1.
fn reshape_shape(t: &[u8], n: i64) -> Result<Vec<u8>, String> {
    let name = string_field(t, TENSOR_NAME)?;
    let all = fields(t)?;
    let data_type = all.iter().find(|x| x.0 == TENSOR_DATA_TYPE && x.1 == WIRE_VARINT).map(|x| {
        let mut r = Proto::new(&x.2[1..]);
        r.varint()
    });
    if !matches!(data_type, Some(Ok(INT64))) {
        return Err(format!("Reshape shape `{name}` is not int64"));
    }
    let rewrite = |v: &mut Vec<i64>| -> Result<(), String> {
        if v.contains(&-1) {
            return Err(format!(
                "Reshape shape `{name}` {v:?} already infers an axis: the batch cannot be made dynamic"
            ));
        }
        if v.first() == Some(&n) {
            v[0] = -1;
        }
        Ok(())
    };
    let mut out = Vec::with_capacity(t.len());
    for (f, w, span, p) in all {
        match (f, p) {
            (TENSOR_RAW_DATA, Some(raw)) => {
                if raw.len() % 8 != 0 {
                    return Err(format!("Reshape shape `{name}` has {} raw bytes", raw.len()));
                }
                let mut v: Vec<i64> =
                    raw.chunks_exact(8).map(|c| i64::from_le_bytes(c.try_into().expect("8"))).collect();
                rewrite(&mut v)?;
                let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
                put_len(&mut out, f, &bytes);
            }
            (TENSOR_INT64_DATA, Some(packed)) => {
                let mut r = Proto::new(packed);
                let mut v = Vec::new();
                while r.pos() < packed.len() {
                    v.push(r.varint()? as i64);
                }
                rewrite(&mut v)?;
                let mut bytes = Vec::new();
                for x in v {
                    put_varint(&mut bytes, x as u64);
                }
                put_len(&mut out, f, &bytes);
            }
            (TENSOR_INT64_DATA, None) if w == WIRE_VARINT => {
                return Err(format!("Reshape shape `{name}` stores int64_data unpacked"));
            }
            _ => out.extend_from_slice(span),
        }
    }
    Ok(out)
}

/// A graph input or output whose first axis becomes `batch`.
fn value_info(v: &[u8]) -> Result<Vec<u8>, String> {
    let name = string_field(v, VALUE_NAME)?;
    let mut out = Vec::with_capacity(v.len() + 8);
    let mut typed = false;
    for (f, _, span, p) in fields(v)? {
        match (f, p) {
            (VALUE_TYPE, Some(ty)) => {
                put_len(
                    &mut out,
                    f,
                    &nested(ty, TYPE_TENSOR, |tt| nested(tt, TENSOR_TYPE_SHAPE, first_dim_symbolic))?,
                );
                typed = true;
            }
            _ => out.extend_from_slice(span),
        }
    }
    if !typed {
        return Err(format!("graph input or output `{name}` has no type"));
    }
    Ok(out)
}

/// `message` with the payload of its `field` messages passed through `f`.
fn nested(
    message: &[u8],
    field: u64,
    f: impl Fn(&[u8]) -> Result<Vec<u8>, String>,
) -> Result<Vec<u8>, String> {
    let mut out = Vec::with_capacity(message.len() + 8);
    for (k, _, span, p) in fields(message)? {
        match (k, p) {
            (k, Some(p)) if k == field => put_len(&mut out, k, &f(p)?),
            _ => out.extend_from_slice(span),
        }
    }
    Ok(out)
}

fn first_dim_symbolic(shape: &[u8]) -> Result<Vec<u8>, String> {
    let mut out = Vec::with_capacity(shape.len() + 8);
    let mut first = true;
    for (k, _, span, _) in fields(shape)? {
        if k == SHAPE_DIM && first {
            let mut dim = Vec::new();
            put_len(&mut dim, DIM_PARAM, BATCH_AXIS.as_bytes());
            put_len(&mut out, SHAPE_DIM, &dim);
            first = false;
        } else {
            out.extend_from_slice(span);
        }
    }
    Ok(out)
}
