// The camera frames, chunk provenance and chunks of a recording, read with @mcap/core's indexed
// reader (CRCs validated): each frame's JPEG (base64 `data` of its foxglove.CompressedImage JSON)
// is written to OUTDIR/<camera>-<frame_seq>.jpg for the test to decode; one JSON object on
// stdout lists the frames' fields (without `data`), the provenance records and the chunk seqs.
//   node mcap_frames.mjs FILE.mcap OUTDIR
import { readFile, writeFile } from "node:fs/promises";
import { McapIndexedReader } from "@mcap/core";
import zstd from "@foxglove/wasm-zstd";

const [path, outDir] = process.argv.slice(2);
const bytes = new Uint8Array(await readFile(path));
await zstd.isLoaded;
const decompressHandlers = {
  zstd: (buffer, decompressedSize) => zstd.decompress(buffer, Number(decompressedSize)),
};
const readable = {
  size: async () => BigInt(bytes.length),
  read: async (offset, length) => bytes.subarray(Number(offset), Number(offset + length)),
};
const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
const out = { cameras: {}, schemas: {}, provenance: [], chunks: [] };
const decoder = new TextDecoder();
for await (const m of reader.readMessages({ validateCrcs: true })) {
  const ch = reader.channelsById.get(m.channelId);
  const topic = ch.topic;
  const msg = JSON.parse(decoder.decode(m.data));
  if (topic.startsWith("/drift/camera/")) {
    out.schemas[topic] = reader.schemasById.get(ch.schemaId).name;
    const jpeg = Buffer.from(msg.data, "base64");
    const file = `${outDir}/${msg.camera}-${msg.frame_seq}.jpg`;
    await writeFile(file, jpeg);
    delete msg.data;
    msg.file = file;
    msg.jpeg_bytes = jpeg.length;
    msg.log_time = m.logTime.toString();
    (out.cameras[topic] ??= []).push(msg);
  } else if (topic === "/drift/provenance") {
    out.provenance.push(msg);
  } else if (topic === "/drift/chunk") {
    out.chunks.push({ seq: msg.seq, source: msg.source, obs_step: msg.obs_step });
  }
}
console.log(JSON.stringify(out));
