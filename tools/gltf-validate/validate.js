#!/usr/bin/env node
// Validate a .glb/.gltf with the Khronos glTF validator; print its JSON report on stdout.
// Exit status: 0 when the report has no errors, 1 when it has, 2 on usage or read failure.
"use strict";
const fs = require("fs");
const path = require("path");
const validator = require("gltf-validator");

async function main() {
  const file = process.argv[2];
  if (!file) {
    process.stderr.write("usage: validate.js FILE.glb\n");
    return 2;
  }
  const data = new Uint8Array(fs.readFileSync(file));
  const dir = path.dirname(file);
  const report = await validator.validateBytes(data, {
    uri: path.basename(file),
    maxIssues: 200,
    externalResourceFunction: (uri) =>
      new Promise((resolve, reject) => {
        fs.readFile(path.join(dir, decodeURIComponent(uri)), (err, buf) => (err ? reject(err) : resolve(new Uint8Array(buf))));
      }),
  });
  process.stdout.write(JSON.stringify(report, null, 2) + "\n");
  return report.issues.numErrors > 0 ? 1 : 0;
}

main().then((code) => process.exit(code), (err) => {
  process.stderr.write(String(err && err.stack ? err.stack : err) + "\n");
  process.exit(2);
});
