#!/usr/bin/env node
// Validates glTF 2.0 files (.glb or .gltf with external buffers) with the Khronos glTF-Validator.
// Prints every issue; exits 1 if any file has an error, 2 on a usage or I/O problem.
// Usage: node validate.js [--max-warnings N] FILE...
'use strict';
const fs = require('fs');
const path = require('path');
const validator = require('gltf-validator');

async function validateFile(file) {
  const bytes = new Uint8Array(fs.readFileSync(file));
  const dir = path.dirname(file);
  return validator.validateBytes(bytes, {
    uri: path.basename(file),
    maxIssues: 0,  // report everything
    externalResourceFunction: (uri) =>
      new Promise((resolve, reject) => {
        fs.readFile(path.join(dir, decodeURIComponent(uri)), (err, data) => (err ? reject(err) : resolve(new Uint8Array(data))));
      }),
  });
}

async function main() {
  const args = process.argv.slice(2);
  let maxWarnings = Infinity;
  const files = [];
  for (let i = 0; i < args.length; ++i) {
    if (args[i] === '--max-warnings') maxWarnings = Number(args[++i]);
    else files.push(args[i]);
  }
  if (files.length === 0 || !Number.isFinite(maxWarnings) && maxWarnings !== Infinity) {
    console.error('usage: validate.js [--max-warnings N] FILE...');
    return 2;
  }
  let failed = false;
  for (const file of files) {
    let report;
    try {
      report = await validateFile(file);
    } catch (e) {
      console.error(`${file}: cannot validate: ${e && e.message ? e.message : e}`);
      return 2;
    }
    const is = report.issues;
    console.log(`${file}: ${is.numErrors} errors, ${is.numWarnings} warnings, ${is.numInfos} infos, ${is.numHints} hints` +
                ` (validator ${report.validatorVersion})`);
    const names = ['error', 'warning', 'info', 'hint'];
    for (const m of is.messages) console.log(`  ${names[m.severity] || m.severity} ${m.code} ${m.pointer || ''}: ${m.message}`);
    if (is.numErrors > 0 || is.numWarnings > maxWarnings) failed = true;
  }
  return failed ? 1 : 0;
}

main().then((code) => process.exit(code), (e) => {
  console.error(e);
  process.exit(2);
});
