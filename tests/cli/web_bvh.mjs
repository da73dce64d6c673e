// tests/cli/web_bvh.mjs - the viewer's BVH upload (clients/web/motion.js loadClip) with fetch
// stubbed: a 200 from POST /v1/bvh becomes the clip the daemon sent (core's frames, its table
// name in the source), a 422 is shown with the daemon's text and a step that works (mdc
// convert with --skeleton), no daemon at all names how to open the page and how to convert, a
// daemon without the endpoint (404) says so, and a rig of a built-in table goes to the daemon
// too: the page has no mapper of its own.
// usage: node web_bvh.mjs MOTION_JS BVH CORE_JSON
import fs from 'node:fs';
const [, , motionJs, bvhPath, coreJson] = process.argv;
const m = await import(motionJs);
const bvh = fs.readFileSync(bvhPath, 'utf8');
const core = JSON.parse(fs.readFileSync(coreJson, 'utf8'));
let fail = 0;
const check = (what, ok, extra = '') => {
  console.log(`${ok ? 'ok     ' : 'not ok '} ${what}${extra ? ': ' + extra : ''}`);
  if (!ok) fail++;
};
const reply = (status, body, json) => ({ ok: status === 200, status,
  text: async () => body, json: async () => json });
let asked = null;

globalThis.fetch = async (url, opt) => { asked = { url, opt };
  return reply(200, '', { name: 'auto', rate: core.rate, joints: core.joints, frames: core.frames,
    explain: { naming: 'Mixamo' } }); };
const c = await m.loadClip(bvh, 'mixamo.bvh');
check('POSTs the BVH text to /v1/bvh', asked.url === '/v1/bvh' && asked.opt.method === 'POST' && asked.opt.body === bvh);
let worst = 0;
core.frames.forEach((fr, f) => fr.forEach((p, j) => p.forEach((v, a) => {
  worst = Math.max(worst, Math.abs(c.frames[f * 51 + j * 3 + a] - Math.fround(v))); })));
check('200: the daemon\'s frames', c.n === core.frames.length && c.rate === core.rate && worst === 0, `worst ${worst}`);
check('200: the table in the source', c.source === 'BVH (auto: Mixamo)', c.source);

globalThis.fetch = async () => reply(422, 'not a humanoid skeleton: no legs found\n');
let msg = '';
try { await m.loadClip(bvh, 'x.bvh'); } catch (e) { msg = e.message; }
check('422: the daemon\'s message and mdc convert --skeleton', msg.includes('no legs found') && msg.includes('mdc convert --in x.bvh --skeleton'), msg);

globalThis.fetch = async () => { throw new Error('Failed to fetch'); };
msg = '';
try { await m.loadClip(bvh, 'x.bvh'); } catch (e) { msg = e.message; }
check('no daemon: how to open the page, how to convert', msg.includes('running mdcd') && msg.includes('mdc convert --in x.bvh --out clip.json'), msg);

globalThis.fetch = async () => reply(404, 'not found');
msg = '';
try { await m.loadClip(bvh, 'x.bvh'); } catch (e) { msg = e.message; }
check('404 (daemon without /v1/bvh): says so and how to convert', msg.includes('no /v1/bvh') && msg.includes('mdc convert --in x.bvh --out clip.json'), msg);

const cmu = process.argv[5];
if (cmu) {
  let called = 0;
  globalThis.fetch = async () => { called++; return reply(500, 'core says no'); };
  const text = fs.readFileSync(cmu, 'utf8');
  let err = '';
  try { await m.loadClip(text, 'cmu.bvh'); } catch (e) { err = e.message; }
  check('a built-in rig goes to core too (one request, no mapper in the page)', called === 1 && err.includes('core says no'), err);
  let sync = '';
  try { m.fileToClip(text, 'cmu.bvh'); } catch (e) { sync = e.message; }
  check('the synchronous reader refuses BVH and names loadClip', sync.includes('loadClip'), sync);
}
process.exit(fail ? 1 : 0);
