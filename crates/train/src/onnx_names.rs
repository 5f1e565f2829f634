//! Names for an exported ONNX graph's inputs and outputs (docs/training.md, "ONNX export"): the
//! exporter names them after its internal tensors, so a user's `session.run({"rgb": ...})` would
//! have to guess. Every graph input that is not an initializer and every graph output is renamed
//! in order, and so is every node input, node output and value-info entry that refers to it, by
//! rewriting the protobuf wire format field by field (fields that are not names are copied
//! byte for byte).

use std::collections::HashMap;

use crate::protowire::{Proto, WIRE_LEN, put_len};

// ModelProto.graph, GraphProto.{node, initializer, input, output, value_info},
// NodeProto.{input, output, attribute}, ValueInfoProto.name, TensorProto.name.
const MODEL_GRAPH: u64 = 7;
const GRAPH_NODE: u64 = 1;
const GRAPH_INITIALIZER: u64 = 5;
const GRAPH_INPUT: u64 = 11;
const GRAPH_OUTPUT: u64 = 12;
const GRAPH_VALUE_INFO: u64 = 13;
const NODE_INPUT: u64 = 1;
const NODE_OUTPUT: u64 = 2;
const VALUE_NAME: u64 = 1;
const TENSOR_NAME: u64 = 8;

/// `model` with its graph inputs named `inputs` and its outputs `outputs` (both in graph order;
/// the counts must match the graph's).
pub fn rename_io(model: &[u8], inputs: &[&str], outputs: &[&str]) -> Result<Vec<u8>, String> {
    map_graph(model, |graph| rename_in_graph(graph, inputs, outputs))
}

/// `model` with its graph (ModelProto.graph) passed through `f`; every other field is copied
/// byte for byte. A model without a graph is an error.
pub(crate) fn map_graph(
    model: &[u8],
    f: impl FnOnce(&[u8]) -> Result<Vec<u8>, String>,
) -> Result<Vec<u8>, String> {
    let mut out = Vec::with_capacity(model.len() + 64);
    let mut r = Proto::new(model);
    let mut f = Some(f);
    loop {
        let start = r.pos();
        let Some((field, wire)) = r.key()? else { break };
        if (field, wire) == (MODEL_GRAPH, WIRE_LEN)
            && let Some(f) = f.take()
        {
            put_len(&mut out, MODEL_GRAPH, &f(r.bytes()?)?);
        } else {
            r.skip(wire)?;
            out.extend_from_slice(&model[start..r.pos()]);
        }
    }
    if f.is_some() {
        return Err("not an ONNX model: no graph".into());
    }
    Ok(out)
}

fn rename_in_graph(graph: &[u8], inputs: &[&str], outputs: &[&str]) -> Result<Vec<u8>, String> {
    // First pass: the names to replace.
    let mut initializers = Vec::new();
    let (mut graph_inputs, mut graph_outputs) = (Vec::new(), Vec::new());
    let mut r = Proto::new(graph);
    while let Some((field, wire)) = r.key()? {
        match (field, wire) {
            (GRAPH_INITIALIZER, WIRE_LEN) => initializers.push(string_field(r.bytes()?, TENSOR_NAME)?),
            (GRAPH_INPUT, WIRE_LEN) => graph_inputs.push(string_field(r.bytes()?, VALUE_NAME)?),
            (GRAPH_OUTPUT, WIRE_LEN) => graph_outputs.push(string_field(r.bytes()?, VALUE_NAME)?),
            (_, w) => r.skip(w)?,
        }
    }
    graph_inputs.retain(|n| !initializers.contains(n));
    if graph_inputs.len() != inputs.len() || graph_outputs.len() != outputs.len() {
        return Err(format!(
            "the graph has {} inputs and {} outputs, {} and {} names were given",
            graph_inputs.len(),
            graph_outputs.len(),
            inputs.len(),
            outputs.len()
        ));
    }
    let mut map: HashMap<String, String> = HashMap::new();
    for (old, new) in graph_inputs.iter().zip(inputs).chain(graph_outputs.iter().zip(outputs)) {
        if map.insert(old.clone(), new.to_string()).is_some() {
            return Err(format!("tensor {old} is both a graph input and an output, or named twice"));
        }
    }
    let mut new_names: Vec<&str> = inputs.iter().chain(outputs).copied().collect();
    if let Some(clash) = new_names.iter().find(|n| initializers.iter().any(|i| i == *n)) {
        return Err(format!("the name {clash} is already a weight of the graph"));
    }
    new_names.sort_unstable();
    if new_names.windows(2).any(|w| w[0] == w[1]) {
        return Err("two inputs or outputs were given the same name".into());
    }
    // Second pass: copy, renaming.
    let mut out = Vec::with_capacity(graph.len() + 64);
    let mut r = Proto::new(graph);
    loop {
        let start = r.pos();
        let Some((field, wire)) = r.key()? else { break };
        match (field, wire) {
            (GRAPH_NODE, WIRE_LEN) => {
                let node = rename_strings(r.bytes()?, &[NODE_INPUT, NODE_OUTPUT], &map)?;
                put_len(&mut out, GRAPH_NODE, &node);
            }
            (GRAPH_INPUT | GRAPH_OUTPUT | GRAPH_VALUE_INFO, WIRE_LEN) => {
                let info = rename_strings(r.bytes()?, &[VALUE_NAME], &map)?;
                put_len(&mut out, field, &info);
            }
            (_, w) => {
                r.skip(w)?;
                out.extend_from_slice(&graph[start..r.pos()]);
            }
        }
    }
    Ok(out)
}

/// The first string of `field` in `message` (empty when absent).
pub(crate) fn string_field(message: &[u8], field: u64) -> Result<String, String> {
    let mut r = Proto::new(message);
    while let Some((f, w)) = r.key()? {
        if (f, w) == (field, WIRE_LEN) {
            return Ok(String::from_utf8_lossy(r.bytes()?).into_owned());
        }
        r.skip(w)?;
    }
    Ok(String::new())
}

/// `message` with the strings of `fields` found in `map` replaced.
fn rename_strings(message: &[u8], fields: &[u64], map: &HashMap<String, String>) -> Result<Vec<u8>, String> {
    let mut out = Vec::with_capacity(message.len() + 16);
    let mut r = Proto::new(message);
    loop {
        let start = r.pos();
        let Some((f, w)) = r.key()? else { break };
        if w == WIRE_LEN && fields.contains(&f) {
            let s = String::from_utf8_lossy(r.bytes()?).into_owned();
            match map.get(&s) {
                Some(new) => put_len(&mut out, f, new.as_bytes()),
                None => out.extend_from_slice(&message[start..r.pos()]),
            }
        } else {
            r.skip(w)?;
            out.extend_from_slice(&message[start..r.pos()]);
        }
    }
    Ok(out)
}
