// `npm pack` makes a tarball that installs offline into a scratch project and imports there by
// its package name: the main export, the three.js helper export, the type declarations, and
// nothing the package does not ship (tests, node_modules).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';

const pkgDir = path.resolve(path.dirname(new URL(import.meta.url).pathname), '..');
const pkg = JSON.parse(fs.readFileSync(path.join(pkgDir, 'package.json'), 'utf8'));

test('npm pack -> npm install of the tarball (offline) -> import by name', { timeout: 120000 }, () => {
  const tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'mdcd-client-pack-'));
  try {
    const out = execFileSync('npm', ['pack', '--json', '--pack-destination', tmp], { cwd: pkgDir, encoding: 'utf8' });
    const [info] = JSON.parse(out);
    const files = info.files.map((f) => f.path).sort();
    console.log(`# ${info.filename}: ${info.size} bytes packed, ${info.unpackedSize} unpacked, ${files.length} files: ${files.join(' ')}`);
    for (const f of ['package.json', 'src/index.js', 'src/index.d.ts', 'src/three.js', 'src/three.d.ts', 'src/decode.js', 'src/client.js'])
      assert.ok(files.includes(f), `${f} is in the tarball`);
    assert.ok(!files.some((f) => f.startsWith('test/') || f.includes('node_modules')), 'no tests or node_modules shipped');
    const proj = path.join(tmp, 'app');
    fs.mkdirSync(proj);
    fs.writeFileSync(path.join(proj, 'package.json'), JSON.stringify({ name: 'scratch', private: true, type: 'module' }));
    execFileSync('npm', ['install', '--offline', '--no-audit', '--no-fund', '--loglevel=error', path.join(tmp, info.filename)], { cwd: proj, encoding: 'utf8' });
    const dep = JSON.parse(fs.readFileSync(path.join(proj, 'package.json'), 'utf8')).dependencies;
    assert.ok(dep[pkg.name], `${pkg.name} recorded as a dependency: ${JSON.stringify(dep)}`);
    assert.ok(!fs.existsSync(path.join(proj, 'node_modules', 'ws')), 'no runtime dependency installed (ws is for the tests only)');
    fs.writeFileSync(path.join(proj, 'probe.mjs'), `
      import { MdcClient, decodeBinary, encodeBinary, MdcError, JOINTS } from '${pkg.name}';
      import { rigFromSkeleton, RigDriver } from '${pkg.name}/three';
      const b = encodeBinary({ type: 'frames', handle: 1, sample: 0, first: 0, count: 1, dim1: 17, dim2: 3, rate: 50, data: new Float32Array(51) });
      let refused = '';
      try { new MdcClient('ws://127.0.0.1:1/', { WebSocket: null }); } catch (e) { refused = e instanceof MdcError ? e.code : 'other'; }
      console.log(JSON.stringify({ joints: JOINTS.length, decoded: decodeBinary(b).count, refused,
        three: typeof rigFromSkeleton === 'function' && typeof RigDriver === 'function' }));
    `);
    const res = JSON.parse(execFileSync('node', ['probe.mjs'], { cwd: proj, encoding: 'utf8' }));
    assert.deepEqual(res, { joints: 17, decoded: 1, refused: 'bad_request', three: true });
    const types = path.join(proj, 'node_modules', pkg.name, pkg.exports['.'].types);
    assert.ok(fs.readFileSync(types, 'utf8').includes('export declare class MdcClient'), 'types installed');
  } finally {
    fs.rmSync(tmp, { recursive: true, force: true });
  }
});
