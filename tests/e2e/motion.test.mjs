// motion.test.mjs - the viewer's motion code (clients/web/motion.js) under node, against core:
// the page reads core's motion JSON to the same positions `mdc convert` writes as CSV, and the
// page's BVH and CSV exports read back through core unchanged. (BVH uploads are mapped by
// core itself, POST /v1/bvh: tests/cli/web_bvh.sh.)
//
//   node motion.test.mjs convert IN.json OUT_PREFIX | compare A.csv B.csv TOL | synthetic
import fs from 'node:fs';
import path from 'node:path';
const here = path.dirname(new URL(import.meta.url).pathname);
const m = await import(path.join(here, '../../clients/web/motion.js'));
const [cmd, ...args] = process.argv.slice(2);
if (cmd === 'convert') { // convert IN.json OUT_PREFIX: writes OUT.csv and OUT.bvh from the page's code
  const [inp, out] = args;
  const c = m.fileToClip(fs.readFileSync(inp, 'utf8'), path.basename(inp));
  fs.writeFileSync(`${out}.csv`, m.clipToCSV(c.frames, c.n, c.rate));
  fs.writeFileSync(`${out}.bvh`, m.clipToBVH(c.frames, c.n, c.rate));
  console.log(`${inp}: ${c.n} frames at ${c.rate.toFixed(3)} Hz via ${c.source}`);
} else if (cmd === 'compare') { // compare A.csv B.csv TOL: worst |difference| over positions
  const [a, b, tol] = args;
  const rd = (p) => fs.readFileSync(p, 'utf8').split('\n').filter((l) => l && !l.startsWith('#')).slice(1).map((l) => l.split(',').slice(2).map(Number));
  const x = rd(a), y = rd(b);
  let worst = 0;
  if (x.length !== y.length) { console.log(`frame counts differ: ${x.length} vs ${y.length}`); process.exit(1); }
  x.forEach((r, i) => r.forEach((v, k) => { worst = Math.max(worst, Math.abs(v - y[i][k])); }));
  console.log(`${path.basename(a)} vs ${path.basename(b)}: ${x.length} frames, worst |difference| ${worst.toExponential(2)} m (tolerance ${tol})`);
  process.exit(worst <= +tol ? 0 : 1);
} else if (cmd === 'synthetic') { // the built-in clips are finite, 17-joint, feet near the ground
  let ok = true;
  for (const k of ['walk', 'run', 'idle', 'wave']) {
    const c = m.syntheticClip(k, 3, 50);
    let minY = Infinity, bad = 0;
    for (let i = 0; i < c.frames.length; i++) { if (!Number.isFinite(c.frames[i])) bad++; if (i % 3 === 1) minY = Math.min(minY, c.frames[i]); }
    console.log(`synthetic ${k}: ${c.n} frames, lowest joint ${minY.toFixed(3)} m, ${bad} non-finite`);
    ok = ok && c.n === 150 && bad === 0 && minY > 0 && minY < 0.2;
  }
  process.exit(ok ? 0 : 1);
} else {
  console.error('usage: node motion.test.mjs convert IN OUT | compare A B TOL | synthetic');
  process.exit(2);
}
