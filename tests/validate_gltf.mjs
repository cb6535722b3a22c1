// Validate glTF 2.0 files with the Khronos glTF-Validator (npm package
// "gltf-validator").
//
// usage: node tests/validate_gltf.mjs <validator-dir> <file.glb|.gltf>...
//
// <validator-dir> is an npm prefix holding node_modules/gltf-validator
// (tests/run_validator.sh installs it there).  For each file this prints the
// number of errors, warnings, infos and hints and every error and warning with
// its JSON pointer.  Exit status: 0 when no file has an error (warnings are
// fine), 1 when some file has an error or cannot be read, 2 on usage errors.

import { createRequire } from 'node:module';
import fs from 'node:fs';
import path from 'node:path';

function usage(message) {
  if (message) console.error(`validate_gltf.mjs: ${message}`);
  console.error('usage: node tests/validate_gltf.mjs <validator-dir> <file.glb|.gltf>...');
  process.exit(2);
}

const [validatorDir, ...files] = process.argv.slice(2);
if (!validatorDir || files.length === 0) usage();

let validator;
try {
  const require = createRequire(path.join(path.resolve(validatorDir), 'package.json'));
  validator = require('gltf-validator');
} catch (err) {
  usage(`cannot load gltf-validator from ${validatorDir}/node_modules: ${err.message}`);
}

const SEVERITY = ['error', 'warning', 'info', 'hint'];

async function validateFile(file) {
  const fullPath = path.resolve(file);
  const data = new Uint8Array(fs.readFileSync(fullPath));
  const baseDir = path.dirname(fullPath);
  return validator.validateBytes(data, {
    uri: path.basename(fullPath),
    maxIssues: 0, // unlimited
    writeTimestamp: false,
    externalResourceFunction: (uri) =>
      fs.promises
        .readFile(path.resolve(baseDir, decodeURIComponent(uri)))
        .then((buf) => new Uint8Array(buf))
        .catch((err) => Promise.reject(err.toString())),
  });
}

let failed = false;
for (const file of files) {
  let report;
  try {
    report = await validateFile(file);
  } catch (err) {
    console.log(`${file}: FAILED to validate: ${err}`);
    failed = true;
    continue;
  }
  const issues = report.issues;
  const verdict = issues.numErrors > 0 ? 'FAIL' : 'ok';
  console.log(
    `${file}: ${issues.numErrors} errors, ${issues.numWarnings} warnings, ` +
      `${issues.numInfos} infos, ${issues.numHints} hints [${verdict}]`,
  );
  for (const msg of issues.messages) {
    if (msg.severity > 1) continue; // infos and hints: counted only
    const where = msg.pointer ?? (msg.offset !== undefined ? `byte ${msg.offset}` : '');
    console.log(`  ${SEVERITY[msg.severity]} ${msg.code} at ${where || '(asset)'}: ${msg.message}`);
  }
  if (issues.numErrors > 0) failed = true;
}
process.exit(failed ? 1 : 0);
