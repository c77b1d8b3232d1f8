// Read an MCAP recording as Foxglove does: @mcap/core's stream reader (CRCs checked, chunks decompressed
// with @mcap/support), every ros2msg schema parsed by @foxglove/rosmsg with ros2: true, every message
// decoded by @foxglove/rosmsg2-serialization's MessageReader.
//
//     node tools/foxglove_reader/read.mjs FILE.mcap
//
// Prints one JSON object: {"schemas": {name: "ok" | error}, "topics": {topic: {"decoded": n, "errors": n,
// "first_error": text}}, "messages": n}. Exits 0 when every schema parsed and every message decoded,
// 1 otherwise, 2 on a bad argument or an unreadable file.
import { readFileSync } from "node:fs";

import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";
import { McapStreamReader } from "@mcap/core";
import { loadDecompressHandlers } from "@mcap/support";

const path = process.argv[2];
if (!path) {
  console.error("usage: node read.mjs FILE.mcap");
  process.exit(2);
}
let data;
try {
  data = readFileSync(path);
} catch (err) {
  console.error(`cannot read ${path}: ${err.message}`);
  process.exit(2);
}

const reader = new McapStreamReader({ decompressHandlers: await loadDecompressHandlers(), validateCrcs: true });
reader.append(new Uint8Array(data.buffer, data.byteOffset, data.byteLength));

const schemas = {};      // name -> "ok" | error text
const readers = new Map();     // schema id -> MessageReader | null
const channels = new Map();    // channel id -> {topic, schemaId}
const topics = {};
let messages = 0;
let failed = false;

for (let record; (record = reader.nextRecord()); ) {
  if (record.type === "Schema") {
    if (record.encoding !== "ros2msg") {
      schemas[record.name] = `not ros2msg: ${record.encoding}`;
      readers.set(record.id, null);
      failed = true;
      continue;
    }
    try {
      const text = new TextDecoder().decode(record.data);
      readers.set(record.id, new MessageReader(parse(text, { ros2: true })));
      schemas[record.name] = "ok";
    } catch (err) {
      schemas[record.name] = String(err.message ?? err);
      readers.set(record.id, null);
      failed = true;
    }
  } else if (record.type === "Channel") {
    channels.set(record.id, { topic: record.topic, schemaId: record.schemaId });
    topics[record.topic] ??= { decoded: 0, errors: 0 };
  } else if (record.type === "Message") {
    messages += 1;
    const channel = channels.get(record.channelId);
    const entry = topics[channel?.topic ?? `channel ${record.channelId}`] ??= { decoded: 0, errors: 0 };
    const messageReader = channel ? readers.get(channel.schemaId) : undefined;
    try {
      if (!messageReader) {
        throw new Error("no parsed schema for its channel");
      }
      messageReader.readMessage(record.data);
      entry.decoded += 1;
    } catch (err) {
      entry.errors += 1;
      entry.first_error ??= String(err.message ?? err);
      failed = true;
    }
  }
}
if (!reader.done()) {
  failed = true;
  topics["(file)"] = { decoded: 0, errors: 1, first_error: "the file ends inside a record" };
}
console.log(JSON.stringify({ schemas, topics, messages }));
process.exit(failed ? 1 : 0);
