#!/usr/bin/env node
// A Foxglove WebSocket client of slam_viewer, for tests and for a look at a
// live viewer: connects with @foxglove/ws-protocol, subscribes to every
// channel, decodes every message against the schema the server advertised
// (protobufjs from the FileDescriptorSet; JSON for JSON channels) and writes
// what it saw as JSON to --out (rewritten every 250 ms, and on SIGTERM/SIGINT).
//
//   node foxglove_check.js --url ws://127.0.0.1:8080/foxglove --out seen.json
//        [--exit-when-quiet-ms N]   (exit once nothing came for N ms after the state)
"use strict";
const fs = require("fs");
const crypto = require("crypto");
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const WebSocket = require("ws");
const protobuf = require("protobufjs");
require("protobufjs/ext/descriptor");

function parseArgs(argv) {
  const args = { url: "", out: "", quietMs: 0 };
  for (let i = 2; i < argv.length; ++i) {
    const next = () => {
      if (i + 1 >= argv.length) throw new Error(`${argv[i]} needs a value`);
      return argv[++i];
    };
    if (argv[i] === "--url") args.url = next();
    else if (argv[i] === "--out") args.out = next();
    else if (argv[i] === "--exit-when-quiet-ms") args.quietMs = Number(next());
    else if (argv[i] === "--help") {
      console.log("usage: foxglove_check.js --url WS_URL --out FILE [--exit-when-quiet-ms N]");
      process.exit(0);
    } else throw new Error(`unknown argument ${argv[i]}`);
  }
  if (!args.url || !args.out) throw new Error("--url and --out are required (--help)");
  return args;
}

let args;
try {
  args = parseArgs(process.argv);
} catch (err) {
  console.error(`foxglove_check: ${err.message}`);
  process.exit(2);
}

const seen = {
  connected: false,
  serverInfo: null,
  subprotocol: "",
  channels: {},  // by topic: schema, counts, decode errors
  schemaErrors: [],
  decodeErrors: [],
  statusMessages: [],
  transform: { count: 0, last: null, parent: "", child: "" },
  trajectory: { count: 0, lastPoses: 0, lastPose: null, frame: "" },
  clouds: { count: 0, distinct: 0, points: 0, badStride: 0 },
  voxels: { count: 0, lastPoints: 0, frame: "" },
  images: { count: 0, jpeg: 0, lastBytes: 0 },
  status: { count: 0, processes: [] },
  closed: false,
};
const cloudHashes = new Map();  // data hash -> points (one entry per keyframe)
const processes = new Set();
const decoders = new Map();  // channel id -> { topic, decode(Uint8Array) }
let lastMessageAt = Date.now();

function write() {
  seen.clouds.distinct = cloudHashes.size;
  seen.clouds.points = [...cloudHashes.values()].reduce((a, b) => a + b, 0);
  seen.status.processes = [...processes].sort();
  const tmp = `${args.out}.tmp`;
  fs.writeFileSync(tmp, JSON.stringify(seen, null, 1));
  fs.renameSync(tmp, args.out);
}

function makeDecoder(channel) {
  if (channel.encoding === "protobuf") {
    if (channel.schemaEncoding !== "protobuf") throw new Error(`schemaEncoding ${channel.schemaEncoding}`);
    // Field names as in the .proto (snake_case).
    const root = protobuf.Root.fromDescriptor(Buffer.from(channel.schema, "base64"));
    const type = root.lookupType(channel.schemaName);
    return (bytes) => type.toObject(type.decode(bytes), { longs: Number, defaults: true });
  }
  if (channel.encoding === "json") {
    JSON.parse(channel.schema);  // a JSON Schema
    const decoder = new TextDecoder();
    return (bytes) => JSON.parse(decoder.decode(bytes));
  }
  throw new Error(`unknown encoding ${channel.encoding}`);
}

function onMessage(topic, schemaName, m) {
  if (topic === "/tf") {
    const t = m;
    seen.transform.count++;
    seen.transform.parent = t.parent_frame_id;
    seen.transform.child = t.child_frame_id;
    seen.transform.last = {
      p: [t.translation.x, t.translation.y, t.translation.z],
      q: [t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w],
    };
  } else if (schemaName === "foxglove.PosesInFrame") {
    seen.trajectory.count++;
    seen.trajectory.frame = m.frame_id;
    seen.trajectory.lastPoses = m.poses.length;
    const p = m.poses[m.poses.length - 1];
    if (p) seen.trajectory.lastPose = { p: [p.position.x, p.position.y, p.position.z] };
  } else if (topic === "/slam/keyframe_cloud") {
    seen.clouds.count++;
    if (m.point_stride === 0 || m.data.length % m.point_stride !== 0) seen.clouds.badStride++;
    const hash = crypto.createHash("sha1").update(m.data).digest("hex");
    cloudHashes.set(hash, m.point_stride ? m.data.length / m.point_stride : 0);
  } else if (topic === "/map/voxels") {
    seen.voxels.count++;
    seen.voxels.frame = m.frame_id;
    seen.voxels.lastPoints = m.point_stride ? m.data.length / m.point_stride : 0;
  } else if (schemaName === "foxglove.CompressedImage") {
    seen.images.count++;
    seen.images.lastBytes = m.data.length;
    if (m.format === "jpeg" && m.data[0] === 0xff && m.data[1] === 0xd8) seen.images.jpeg++;
  } else if (topic === "/status") {
    seen.status.count++;
    processes.add(m.process);
  }
}

const ws = new WebSocket(args.url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
const client = new FoxgloveClient({ ws });
client.on("open", () => {
  seen.connected = true;
  seen.subprotocol = ws.protocol;
});
client.on("error", (err) => {
  console.error(`foxglove_check: ${err && err.message ? err.message : err}`);
});
client.on("close", () => {
  seen.closed = true;
  write();
  process.exit(seen.connected ? 0 : 1);
});
client.on("serverInfo", (info) => {
  seen.serverInfo = info;
});
client.on("status", (s) => seen.statusMessages.push(s));
client.on("advertise", (channels) => {
  for (const c of channels) {
    seen.channels[c.topic] = { id: c.id, encoding: c.encoding, schemaName: c.schemaName, messages: 0 };
    try {
      decoders.set(c.id, { topic: c.topic, schemaName: c.schemaName, decode: makeDecoder(c) });
    } catch (err) {
      seen.schemaErrors.push(`${c.topic}: ${err.message}`);
      continue;
    }
    const sub = client.subscribe(c.id);
    decoders.get(c.id).subscription = sub;
  }
});
client.on("message", ({ subscriptionId, data }) => {
  for (const [, d] of decoders) {
    if (d.subscription !== subscriptionId) continue;
    // Statuses keep coming after a run: they do not count as activity.
    if (d.topic !== "/status") lastMessageAt = Date.now();
    seen.channels[d.topic].messages++;
    try {
      const bytes = new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
      onMessage(d.topic, d.schemaName, d.decode(bytes));
    } catch (err) {
      if (seen.decodeErrors.length < 20) seen.decodeErrors.push(`${d.topic}: ${err.message}`);
    }
    return;
  }
});

setInterval(() => {
  write();
  if (args.quietMs > 0 && seen.connected && Date.now() - lastMessageAt > args.quietMs) {
    client.close();
  }
}, 250);
for (const sig of ["SIGTERM", "SIGINT"]) {
  process.on(sig, () => {
    write();
    process.exit(0);
  });
}
