// Runs the exported DrifOv head with ONNX Runtime's CPU execution provider (onnxruntime-node)
// and prints one JSON object: the per-call times (ms) and the output chunk.
//
//   NODE_PATH=DIR/node_modules node ort_runner.js MODEL.onnx INPUTS.json THREADS CALLS
//
// INPUTS.json names, per model input, a raw little-endian file, its dtype and its shape.
"use strict";
const fs = require("fs");
const path = require("path");
const ort = require("onnxruntime-node");

async function main() {
  const [model, inputsJson, threads, calls] = process.argv.slice(2);
  const spec = JSON.parse(fs.readFileSync(inputsJson, "utf8"));
  const feeds = {};
  for (const [name, t] of Object.entries(spec)) {
    const buf = fs.readFileSync(path.join(path.dirname(inputsJson), t.file));
    const ab = buf.buffer.slice(buf.byteOffset, buf.byteOffset + buf.byteLength);
    const data = t.dtype === "bool" ? new Uint8Array(ab).map((v) => (v ? 1 : 0)) :
                                      new Float32Array(ab);
    feeds[name] = new ort.Tensor(t.dtype, data, t.shape);
  }
  const t0 = process.hrtime.bigint();
  const session = await ort.InferenceSession.create(model, {
    executionProviders: ["cpu"],
    intraOpNumThreads: Number(threads),
    interOpNumThreads: 1,
    executionMode: "sequential",
    graphOptimizationLevel: "all",
  });
  const loadMs = Number(process.hrtime.bigint() - t0) / 1e6;
  let out = null;
  for (let i = 0; i < 2; i++) out = await session.run(feeds);  // warm-up
  const ms = [];
  for (let i = 0; i < Number(calls); i++) {
    const s = process.hrtime.bigint();
    out = await session.run(feeds);
    ms.push(Number(process.hrtime.bigint() - s) / 1e6);
  }
  const first = out[session.outputNames[0]];
  process.stdout.write(JSON.stringify({
    ort_version: ort.env.versions ? ort.env.versions.common : "unknown",
    load_ms: loadMs,
    new_features_ms: ms,
    output_shape: first.dims,
    output: Array.from(first.data),
  }));
}

main().catch((e) => {
  process.stderr.write(String(e && e.stack ? e.stack : e) + "\n");
  process.exit(1);
});
