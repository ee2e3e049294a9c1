#!/usr/bin/env node
// Reads a TF.js graph model (model.json + weight shards), runs it once in plain Node with the
// pure-JS CPU backend on a fixed, seeded input, and writes what the ONNX writer
// (tfjs_to_onnx.py) needs:
//   OUT/graph.json    the nodes (op, inputs, attributes), each output's shape and dtype, and for
//                     every "static" output (one that depends on constants and the fixed input
//                     shape only: weights, Shape/Size chains) where its value lies in values.bin;
//                     plus the input and output names and the reference files below
//   OUT/values.bin    the static values, little-endian float32 / int32, back to back
//   OUT/input.bin     the fixed input (int32 or float32, NHWC)
//   OUT/output_K.bin  TF.js's reference value of output K (float32)
//
// usage: node tfjs_dump.js MODEL.json OUT_DIR --input NAME=1,H,W,3[:int32|:float32]
//        [--range LO,HI] [--outputs a:0,b:0] [--seed N] [--all-values]
// --all-values also stores every non-static value (to debug a conversion tensor by tensor).
// TF.js is found through NODE_PATH (set by setup_models.sh to the npm cache's node_modules).
'use strict';

const fs = require('fs');
const path = require('path');

function Fail(message) {
  process.stderr.write(`tfjs_dump: ${message}\n`);
  process.exit(1);
}

function ParseArgs(argv) {
  const args = { positional: [], range: null, outputs: null, seed: 12345, all: false };
  for (let i = 0; i < argv.length; ++i) {
    const a = argv[i];
    if (a === '--input') args.input = argv[++i];
    else if (a === '--range') args.range = argv[++i].split(',').map(Number);
    else if (a === '--outputs') args.outputs = argv[++i].split(',');
    else if (a === '--seed') args.seed = Number(argv[++i]);
    else if (a === '--all-values') args.all = true;  // for debugging a conversion
    else args.positional.push(a);
  }
  if (args.positional.length !== 2 || !args.input) {
    Fail('usage: tfjs_dump.js MODEL.json OUT_DIR --input NAME=1,H,W,3[:int32] [--range LO,HI]');
  }
  const m = /^([^=]+)=([0-9,]+)(?::(int32|float32))?$/.exec(args.input);
  if (!m) Fail(`bad --input '${args.input}' (want NAME=1,H,W,3[:int32])`);
  args.inputName = m[1];
  args.inputShape = m[2].split(',').map(Number);
  args.inputDtype = m[3] || 'float32';
  if (!args.range) args.range = args.inputDtype === 'int32' ? [0, 255] : [0, 1];
  return args;
}

// Deterministic uniform numbers in [0, 1) (a 32-bit LCG; the input must not depend on the
// platform or the Node version).
function MakeRandom(seed) {
  let state = seed >>> 0;
  return () => {
    state = (Math.imul(state, 1664525) + 1013904223) >>> 0;
    return state / 4294967296;
  };
}

// Number of outputs a node of this op produces (TF ops with several outputs).
function OutputCount(node) {
  const attr = node.attr || {};
  switch (node.op) {
    case 'Unpack':
      return Number(attr.num.i);
    case 'Split':
    case 'SplitV':
      return Number(attr.num_split.i);
    case 'TopKV2':
      return 2;
    default:
      return 1;
  }
}

function TensorName(ref) {
  // "a" -> "a:0", "a:1" stays, "^a" (control input) -> null.
  if (ref.startsWith('^')) return null;
  return /:\d+$/.test(ref) ? ref : `${ref}:0`;
}

async function Main() {
  const args = ParseArgs(process.argv.slice(2));
  const tf = require('@tensorflow/tfjs-core');
  require('@tensorflow/tfjs-backend-cpu');
  const tfconv = require('@tensorflow/tfjs-converter');
  await tf.setBackend('cpu');

  const [modelPath, outDir] = args.positional;
  const model = JSON.parse(fs.readFileSync(modelPath, 'utf8'));
  if (model.format !== 'graph-model') Fail(`${modelPath}: not a TF.js graph model`);
  const weightSpecs = [];
  const shards = [];
  for (const group of model.weightsManifest) {
    weightSpecs.push(...group.weights);
    for (const p of group.paths) {
      const file = path.join(path.dirname(modelPath), p);
      if (!fs.existsSync(file)) Fail(`${modelPath}: missing weight shard ${file}`);
      shards.push(fs.readFileSync(file));
    }
  }
  const all = Buffer.concat(shards);
  const weightData = all.buffer.slice(all.byteOffset, all.byteOffset + all.byteLength);
  const handler = {
    load: async () => ({
      modelTopology: model.modelTopology,
      weightSpecs,
      weightData,
      format: model.format,
      generatedBy: model.generatedBy,
      convertedBy: model.convertedBy,
      signature: model.signature,
      userDefinedMetadata: model.userDefinedMetadata,
    }),
  };
  const graphModel = await tfconv.loadGraphModel(handler);

  const nodes = model.modelTopology.node;
  const byName = new Map(nodes.map((n) => [n.name, n]));
  const inputNode = byName.get(args.inputName.replace(/:0$/, ''));
  if (!inputNode || inputNode.op !== 'Placeholder') Fail(`no Placeholder '${args.inputName}'`);
  let outputs = args.outputs;
  if (!outputs) {
    if (!model.signature || !model.signature.outputs) Fail('no signature: pass --outputs');
    outputs = Object.values(model.signature.outputs).map((o) => o.name);
  }

  // The fixed input.
  const rand = MakeRandom(args.seed);
  const count = args.inputShape.reduce((a, b) => a * b, 1);
  const [lo, hi] = args.range;
  let inputValues;
  if (args.inputDtype === 'int32') {
    inputValues = new Int32Array(count);
    for (let i = 0; i < count; ++i) inputValues[i] = lo + Math.floor(rand() * (hi - lo + 1));
  } else {
    inputValues = new Float32Array(count);
    for (let i = 0; i < count; ++i) inputValues[i] = lo + rand() * (hi - lo);
  }
  const input = tf.tensor(inputValues, args.inputShape, args.inputDtype);

  // Static outputs: constants, shape queries of anything, and ops whose inputs are all static.
  const isStatic = new Map();
  const order = [];
  const visiting = new Set();
  function Visit(name) {
    if (isStatic.has(name)) return;
    if (visiting.has(name)) Fail(`cycle at ${name} (control flow is not supported)`);
    visiting.add(name);
    const node = byName.get(name);
    if (!node) Fail(`unknown node ${name}`);
    const inputs = (node.input || []).map(TensorName).filter((x) => x);
    for (const i of inputs) Visit(i.replace(/:\d+$/, ''));
    let s;
    if (node.op === 'Placeholder') s = false;
    else if (node.op === 'Const' || node.op === 'Shape' || node.op === 'Size') s = true;
    else s = inputs.every((i) => isStatic.get(i.replace(/:\d+$/, '')));
    isStatic.set(name, s);
    visiting.delete(name);
    order.push(name);
  }
  for (const o of outputs) Visit(o.replace(/:\d+$/, ''));

  // Run once, asking for every tensor of the graph that the outputs need.
  const tensorNames = [];
  for (const name of order) {
    const node = byName.get(name);
    if (node.op === 'Placeholder') continue;
    for (let k = 0; k < OutputCount(node); ++k) tensorNames.push(`${name}:${k}`);
  }
  const feed = {};
  feed[`${inputNode.name}:0`] = input;
  let results = graphModel.execute(feed, tensorNames);
  if (!Array.isArray(results)) results = [results];
  const values = new Map();
  tensorNames.forEach((n, i) => values.set(n, results[i]));
  values.set(`${inputNode.name}:0`, input);

  fs.mkdirSync(outDir, { recursive: true });
  const chunks = [];
  let offset = 0;
  const graphNodes = [];
  for (const name of order) {
    const node = byName.get(name);
    const outs = [];
    for (let k = 0; k < OutputCount(node); ++k) {
      const t = values.get(`${name}:${k}`);
      const out = { shape: t.shape, dtype: t.dtype };
      if (isStatic.get(name) || args.all) {
        // The CPU backend may hand out another type's array (a cast shares its input's values).
        let data = t.dataSync();
        if (t.dtype === 'float32') {
          if (!(data instanceof Float32Array)) data = Float32Array.from(data);
        } else if (t.dtype === 'int32' || t.dtype === 'bool') {
          if (!(data instanceof Int32Array)) data = Int32Array.from(data);
        } else {
          Fail(`${name}: static tensor of dtype ${t.dtype}`);
        }
        const bytes = Buffer.from(data.buffer, data.byteOffset, data.byteLength);
        out.offset = offset;
        out.bytes = bytes.length;
        chunks.push(bytes);
        offset += bytes.length;
      }
      outs.push(out);
    }
    graphNodes.push({
      name,
      op: node.op,
      inputs: (node.input || []).map(TensorName).filter((x) => x),
      attr: node.attr || {},
      static: isStatic.get(name),
      outputs: outs,
    });
  }
  fs.writeFileSync(path.join(outDir, 'values.bin'), Buffer.concat(chunks));
  const refFiles = [];
  outputs.forEach((o, k) => {
    const t = values.get(TensorName(o));
    const data = Float32Array.from(t.dataSync());
    const file = `output_${k}.bin`;
    fs.writeFileSync(path.join(outDir, file), Buffer.from(data.buffer));
    refFiles.push({ name: TensorName(o), shape: t.shape, file });
  });
  fs.writeFileSync(path.join(outDir, 'input.bin'), Buffer.from(inputValues.buffer));
  const info = {
    model: path.resolve(modelPath),
    input: { name: `${inputNode.name}:0`, shape: args.inputShape, dtype: args.inputDtype,
             range: args.range, seed: args.seed, file: 'input.bin' },
    outputs: refFiles,
    nodes: graphNodes,
  };
  fs.writeFileSync(path.join(outDir, 'graph.json'), JSON.stringify(info));
  process.stdout.write(`tfjs_dump: ${graphNodes.length} nodes, ${offset} static bytes -> ${outDir}\n`);
}

Main().catch((e) => Fail(e.stack || String(e)));
