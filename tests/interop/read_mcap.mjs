// Read an MCAP file with the TypeScript reference reader (@mcap/core) and print what it holds as JSON.
//
//   SEC_INTEROP_MODULES=/path/to/node_modules node read_mcap.mjs FILE.mcap
//
// Two independent passes: the indexed reader (summary, chunk indexes, metadata and attachment
// indexes) and the stream reader with CRC validation, record by record. Every message body is
// parsed as JSON, as Foxglove does for the "json" message encoding.
import { readFile } from "node:fs/promises";
import { createRequire } from "node:module";
import { join } from "node:path";

const modules = process.env.SEC_INTEROP_MODULES;
if (!modules) {
  console.error("set SEC_INTEROP_MODULES to a node_modules folder holding @mcap/core and fzstd");
  process.exit(3);
}
const require = createRequire(join(modules, "noop.js"));
const { McapIndexedReader, McapStreamReader } = require("@mcap/core");
const fzstd = require("fzstd");

const decompressHandlers = {
  zstd: (buffer, size) => fzstd.decompress(buffer, new Uint8Array(Number(size))),
};

const path = process.argv[2];
const bytes = new Uint8Array(await readFile(path));
const readable = {
  size: async () => BigInt(bytes.byteLength),
  read: async (offset, size) => bytes.subarray(Number(offset), Number(offset + size)),
};

const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
const channels = [...reader.channelsById.values()].map((c) => {
  const s = reader.schemasById.get(c.schemaId);
  return { id: c.id, topic: c.topic, messageEncoding: c.messageEncoding, schemaName: s?.name,
           schemaEncoding: s?.encoding, schema: s ? JSON.parse(new TextDecoder().decode(s.data)) : null };
});
const messages = {};
for await (const m of reader.readMessages({ validateCrcs: true })) {
  const topic = reader.channelsById.get(m.channelId).topic;
  const entry = (messages[topic] ??= { count: 0, first: null, logTimes: [] });
  const body = JSON.parse(new TextDecoder().decode(m.data));
  if (entry.count === 0) entry.first = body;
  if (entry.logTimes.length < 20) entry.logTimes.push(m.logTime.toString());
  entry.count++;
}
const metadata = [];
for await (const m of reader.readMetadata()) metadata.push({ name: m.name, metadata: Object.fromEntries(m.metadata) });
const attachments = [];
for await (const a of reader.readAttachments({ validateCrcs: true })) {
  attachments.push({ name: a.name, mediaType: a.mediaType, text: new TextDecoder().decode(a.data) });
}

// second pass: the stream reader, validating CRCs, counting records by type
const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
stream.append(bytes);
const records = {};
for (let r; (r = stream.nextRecord()); ) records[r.type] = (records[r.type] ?? 0) + 1;

console.log(JSON.stringify({
  profile: reader.header.profile, library: reader.header.library,
  statistics: reader.statistics ? { messageCount: reader.statistics.messageCount.toString(),
                                    chunkCount: reader.statistics.chunkCount } : null,
  channels, messages, metadata, attachments, records, streamDone: stream.done(),
}));
