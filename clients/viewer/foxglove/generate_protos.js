#!/usr/bin/env node
// Writes the .proto files of the Foxglove schemas into OUT_DIR/foxglove/,
// from the npm package @foxglove/schemas (pinned by package-lock.json here),
// which ships the schema definitions and their proto generator rather than
// .proto files. Run by CMake at build time; the output stays in the build
// tree (never committed).
"use strict";
const fs = require("fs");
const path = require("path");

const outDir = process.argv[2];
if (!outDir) {
  console.error("usage: generate_protos.js OUT_DIR");
  process.exit(2);
}
let schemas;
try {
  schemas = require("@foxglove/schemas/internal");
} catch (err) {
  console.error(
    "generate_protos.js: @foxglove/schemas is missing: run `npm ci` in clients/viewer/foxglove " +
      "(deploy/install_deps.sh does) (" + err.message + ")");
  process.exit(1);
}
const { foxgloveMessageSchemas, foxgloveEnumSchemas, generateProto } = schemas;
fs.mkdirSync(path.join(outDir, "foxglove"), { recursive: true });
let written = 0;
for (const schema of Object.values(foxgloveMessageSchemas)) {
  if (schema.protoEquivalent != undefined) continue;  // google.protobuf.Timestamp, Duration
  const enums = Object.values(foxgloveEnumSchemas).filter((e) => e.parentSchemaName === schema.name);
  const file = path.join(outDir, "foxglove", `${schema.name}.proto`);
  const text = generateProto(schema, enums);
  // Unchanged files keep their time stamp: protoc and the compiler rerun only when needed.
  if (!fs.existsSync(file) || fs.readFileSync(file, "utf8") !== text) fs.writeFileSync(file, text);
  ++written;
}
console.log(`generate_protos.js: ${written} schemas in ${path.join(outDir, "foxglove")}`);
