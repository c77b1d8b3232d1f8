// Connects to a Foxglove WebSocket server (run.py --live) with Foxglove's own client
// (@foxglove/ws-protocol over ws), lists its channels, subscribes to the given topics and decodes each
// message with Foxglove's ROS 2 parser. Prints one JSON line: the channels, per topic the messages
// decoded and the errors, the server's newest time, and a digest of the first decoded message per topic.
//
//   node tools/foxglove_reader/live.mjs ws://localhost:8765 SECONDS [--until-each] TOPIC...
//
// --until-each: end as soon as every one of the topics has a decoded message (SECONDS is then the most
// it waits).
import wsProtocol from "@foxglove/ws-protocol";
import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";
import WebSocket from "ws";

const { FoxgloveClient } = wsProtocol;
// foxglove-sdk servers speak the protocol of ws-protocol under its newer name (ws-protocol still offers
// the old one, which they refuse with HTTP 400)
const SUBPROTOCOL = "foxglove.sdk.v1";

const [url, seconds, ...rest] = process.argv.slice(2);
const untilEach = rest[0] === "--until-each";
const wanted = untilEach ? rest.slice(1) : rest;
const out = { channels: [], topics: {}, time: null, first: {}, errors: [] };
const readers = new Map();   // subscription id -> [topic, MessageReader]

const client = new FoxgloveClient({ ws: new WebSocket(url, [SUBPROTOCOL]) });
client.on("error", (e) => out.errors.push(String(e?.message ?? e)));
client.on("serverInfo", (info) => { out.server = { name: info.name, capabilities: info.capabilities }; });
client.on("time", (t) => { out.time = Number(t.timestamp); });
client.on("advertise", (channels) => {
  for (const ch of channels) {
    out.channels.push(ch.topic);
    if (!wanted.includes(ch.topic) || [...readers.values()].some(([t]) => t === ch.topic)) continue;
    try {
      const reader = new MessageReader(parse(ch.schema, { ros2: true }));
      const id = client.subscribe(ch.id);
      readers.set(id, [ch.topic, reader]);
      out.topics[ch.topic] = { decoded: 0, errors: 0, encoding: ch.encoding, schemaEncoding: ch.schemaEncoding };
    } catch (e) {
      out.errors.push(`${ch.topic}: ${e.message}`);
    }
  }
});
client.on("message", ({ subscriptionId, data }) => {
  const entry = readers.get(subscriptionId);
  if (!entry) return;
  const [topic, reader] = entry;
  try {
    const msg = reader.readMessage(new Uint8Array(data.buffer, data.byteOffset, data.byteLength));
    out.topics[topic].decoded += 1;
    if (untilEach && wanted.every((t) => out.topics[t]?.decoded > 0)) setTimeout(finish, 0);
    if (!(topic in out.first)) {
      if (msg.transforms) out.first[topic] = { transforms: msg.transforms.map((t) => [t.header.frame_id, t.child_frame_id]) };
      else if (msg.markers) out.first[topic] = { markers: msg.markers.map((m) => [m.ns, m.type]) };
      else out.first[topic] = { keys: Object.keys(msg) };
    }
  } catch (e) {
    out.topics[topic].errors += 1;
    out.errors.push(`${topic}: ${e.message}`);
  }
});
// after SECONDS, or when the server goes away (the run ended), whichever comes first
let done = false;
function finish() {
  if (done) return;
  done = true;
  console.log(JSON.stringify(out));
  client.close();
  process.exit(0);
}
client.on("close", finish);
setTimeout(finish, Number(seconds) * 1000);
