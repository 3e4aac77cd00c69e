// Independent check of an MCAP file with @mcap/core (the reference TypeScript reader): every
// record through McapStreamReader with CRC validation, every message again through
// McapIndexedReader (summary, chunk indexes, message indexes), and the data-section and summary
// CRCs recomputed here. Prints one JSON object; exits 1 on any inconsistency.
//   node mcap_check.mjs FILE.mcap
import { readFile } from "node:fs/promises";
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import zstd from "@foxglove/wasm-zstd";

const path = process.argv[2];
const bytes = new Uint8Array(await readFile(path));
await zstd.isLoaded;
const decompressHandlers = {
  zstd: (buffer, decompressedSize) => zstd.decompress(buffer, Number(decompressedSize)),
};

// CRC-32 (IEEE 802.3, reflected, as zlib's and MCAP's); Node's zlib.crc32 needs Node >= 20.15.
const CRC_TABLE = new Uint32Array(256).map((_, n) => {
  let c = n;
  for (let k = 0; k < 8; k++) c = c & 1 ? 0xedb88320 ^ (c >>> 1) : c >>> 1;
  return c >>> 0;
});
const crc32 = (b) => {
  let c = 0xffffffff;
  for (let i = 0; i < b.length; i++) c = CRC_TABLE[(c ^ b[i]) & 0xff] ^ (c >>> 8);
  return (c ^ 0xffffffff) >>> 0;
};

const fail = (msg) => {
  console.log(JSON.stringify({ ok: false, error: msg }));
  process.exit(1);
};

// 1. Streaming: every record, chunk CRCs checked.
const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
stream.append(bytes);
const opcodes = {};
const streamTopics = {};
const channels = new Map();
let attachments = 0;
let dataEnd;
let footer;
for (let rec; (rec = stream.nextRecord()); ) {
  opcodes[rec.type] = (opcodes[rec.type] ?? 0) + 1;
  if (rec.type === "Channel") channels.set(rec.id, rec.topic);
  if (rec.type === "Message") {
    const t = channels.get(rec.channelId);
    streamTopics[t] = (streamTopics[t] ?? 0) + 1;
    JSON.parse(new TextDecoder().decode(rec.data)); // every message is JSON
  }
  if (rec.type === "Attachment") attachments++;
  if (rec.type === "DataEnd") dataEnd = rec;
  if (rec.type === "Footer") footer = rec;
}
if (!stream.done()) fail("the stream reader did not reach the end of a complete file");
if (!dataEnd || !footer) fail("no DataEnd or Footer record");

// 2. The CRCs of the data section and of the summary.
const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
const footerStart = bytes.length - 8 - (1 + 8 + 20);
const summaryStart = Number(footer.summaryStart);
const dataEndStart = summaryStart - (1 + 8 + 4);
if (view.getUint8(dataEndStart) !== 0x0f) fail("DataEnd is not right before the summary");
const dataCrc = crc32(bytes.subarray(0, dataEndStart));
if (dataCrc !== dataEnd.dataSectionCrc) fail(`data section CRC ${dataCrc} != ${dataEnd.dataSectionCrc}`);
const summaryCrc = crc32(bytes.subarray(summaryStart, footerStart + 1 + 8 + 16));
if (summaryCrc !== footer.summaryCrc) fail(`summary CRC ${summaryCrc} != ${footer.summaryCrc}`);

// 3. Indexed: summary, statistics, chunk and message indexes.
const readable = {
  size: async () => BigInt(bytes.length),
  read: async (offset, length) => bytes.subarray(Number(offset), Number(offset + length)),
};
const indexed = await McapIndexedReader.Initialize({ readable, decompressHandlers });
const indexedTopics = {};
let last = -1n;
for await (const m of indexed.readMessages({ validateCrcs: true })) {
  const t = indexed.channelsById.get(m.channelId).topic;
  indexedTopics[t] = (indexedTopics[t] ?? 0) + 1;
  if (m.logTime < last) fail("indexed messages out of log-time order");
  last = m.logTime;
}
const stats = indexed.statistics;
const statTopics = {};
for (const [id, n] of stats.channelMessageCounts) statTopics[indexed.channelsById.get(id).topic] = Number(n);
const same = (a, b) => JSON.stringify(Object.entries(a).sort()) === JSON.stringify(Object.entries(b).sort());
if (!same(streamTopics, indexedTopics)) fail("stream and indexed readers disagree on message counts");
if (!same(streamTopics, Object.fromEntries(Object.entries(statTopics).filter(([, n]) => n > 0)))) {
  fail("Statistics.channelMessageCounts disagree with the messages");
}
let configText = null;
for await (const a of indexed.readAttachments({ name: "config.yaml", validateCrcs: true })) {
  configText = new TextDecoder().decode(a.data);
}
console.log(JSON.stringify({
  ok: true,
  profile: indexed.header.profile,
  library: indexed.header.library,
  opcodes,
  topics: streamTopics,
  messages: Number(stats.messageCount),
  chunks: stats.chunkCount,
  chunk_indexes: indexed.chunkIndexes.length,
  schemas: indexed.schemasById.size,
  channels: indexed.channelsById.size,
  attachments,
  config_bytes: configText === null ? -1 : configText.length,
  compression: [...new Set(indexed.chunkIndexes.map((c) => c.compression))],
}));
