// Checks web_static/vendor/: every file matches its SHA-256 in MANIFEST.json, nothing unlisted is
// there, each package's licence file is present, and the vendored versions equal both
// package.json's pins and what node_modules holds (byte for byte, when node_modules is present).
// Reference: MANIFEST.json written by tests/browser/tools/vendor.mjs; pins in package.json.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { createHash } from 'node:crypto';
import { existsSync, readdirSync, readFileSync, statSync } from 'node:fs';
import { dirname, join, relative } from 'node:path';
import { fileURLToPath } from 'node:url';
import { VENDORED } from './lib/vendor_files.mjs';

const root = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
const vendor = join(root, 'web_static', 'vendor');
const manifest = JSON.parse(readFileSync(join(vendor, 'MANIFEST.json'), 'utf8'));
const pkgJson = JSON.parse(readFileSync(join(root, 'package.json'), 'utf8'));
const sha256 = (p) => createHash('sha256').update(readFileSync(p)).digest('hex');

function walk(dir) {
  return readdirSync(dir).flatMap((n) => {
    const p = join(dir, n);
    return statSync(p).isDirectory() ? walk(p) : [relative(vendor, p)];
  });
}

test('every vendored file matches its manifest checksum', () => {
  let n = 0;
  for (const [name, pkg] of Object.entries(manifest.packages)) {
    for (const [file, meta] of Object.entries(pkg.files)) {
      const p = join(vendor, file);
      assert.ok(existsSync(p), `${name}: ${file} missing`);
      assert.match(meta.sha256, /^[0-9a-f]{64}$/, `${file}: malformed sha256`);
      assert.equal(sha256(p), meta.sha256, `${file}: checksum differs from MANIFEST.json`);
      n++;
    }
  }
  assert.ok(n >= 6, `expected at least 6 vendored files, manifest lists ${n}`);
});

test('nothing unlisted sits in web_static/vendor', () => {
  const listed = new Set(['MANIFEST.json']);
  for (const pkg of Object.values(manifest.packages)) for (const f of Object.keys(pkg.files)) listed.add(f);
  const extra = walk(vendor).filter((f) => !listed.has(f.split('\\').join('/')));
  assert.deepEqual(extra, [], 'files in web_static/vendor not in MANIFEST.json');
});

test('manifest covers exactly the declared vendored packages and files', () => {
  assert.deepEqual(Object.keys(manifest.packages).sort(), VENDORED.map((v) => v.package).sort());
  for (const v of VENDORED) {
    const want = v.files.map(([, dst]) => `${v.dir}/${dst}`).sort();
    assert.deepEqual(Object.keys(manifest.packages[v.package].files).sort(), want, v.package);
  }
});

test('licence files are vendored and name the licence', () => {
  for (const [name, pkg] of Object.entries(manifest.packages)) {
    assert.equal(pkg.license, 'MIT', `${name}: unexpected licence ${pkg.license}`);
    const text = readFileSync(join(vendor, pkg.license_file), 'utf8');
    assert.match(text, /MIT License/, `${name}: licence file does not state the MIT licence`);
    assert.match(text, /Permission is hereby granted/, `${name}: licence text incomplete`);
  }
});

test('vendored versions equal package.json pins', () => {
  for (const [name, pkg] of Object.entries(manifest.packages)) {
    const pin = (pkgJson.dependencies || {})[name] ?? (pkgJson.devDependencies || {})[name];
    assert.ok(pin, `${name} is not pinned in package.json`);
    assert.equal(pkg.version, pin, `${name}: vendored ${pkg.version}, package.json pins ${pin}`);
  }
});

test('three.js build carries the vendored revision', () => {
  const src = readFileSync(join(vendor, 'three', 'three.module.min.js'), 'utf8');
  const rev = manifest.packages.three.version.split('.')[1];
  assert.ok(src.includes(`"${rev}"`), `three.module.min.js does not contain REVISION "${rev}"`);
});

test('vendored files are byte-identical to node_modules and its versions', () => {
  // The browser suite itself needs node_modules (playwright-core), so its absence is a fault.
  assert.ok(existsSync(join(root, 'node_modules')), 'node_modules absent (run deploy/install-deps.sh)');
  for (const [name, pkg] of Object.entries(manifest.packages)) {
    const installed = JSON.parse(readFileSync(join(root, 'node_modules', name, 'package.json'), 'utf8'));
    assert.equal(installed.version, pkg.version, `${name}: node_modules has ${installed.version}`);
    for (const [file, meta] of Object.entries(pkg.files)) {
      assert.equal(sha256(join(root, meta.source)), meta.sha256, `${file} differs from ${meta.source}`);
    }
  }
});
