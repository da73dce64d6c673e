// viewer.test.mjs - end-to-end test of the browser viewer served by a real mdcd.
//
//   MDC_VIEWER_URL=http://127.0.0.1:PORT/ node viewer.test.mjs
//
// Debian's chromium (headless, no sandbox, SwiftShader WebGL) driven by playwright-core:
// open the page, request a transition (binary and JSON encodings), check that every frame
// and IMU row arrived, that the canvas really drew a skeleton (pixels in the part colours,
// read back from the WebGL canvas) and that scrubbing to the gap shows the transition colour,
// check the exports, a clip uploaded as BVH, a clip sampled from the model, and two error
// paths (a gap over the server's limit: the server's `out_of_range` shown in the page; a broken
// upload). As a user meets the page: clip A is previewed before the first transition, the play
// button shows its state, the IMU panel lists the ticked sensors ("No IMU sensors chosen." only
// when none is ticked) with an x/y/z legend, an error clears the stale transition and names the
// field by its label (not its wire path), and at 800 px the sidebar folds behind a button.
// Screenshots go to $MDC_E2E_ARTIFACTS (default tests/e2e/artifacts/).
import { chromium } from 'playwright-core';
import fs from 'node:fs';
import path from 'node:path';

const url = process.env.MDC_VIEWER_URL;
const exe = process.env.MDC_CHROMIUM || '/usr/bin/chromium';
const art = process.env.MDC_E2E_ARTIFACTS || path.join(path.dirname(new URL(import.meta.url).pathname), 'artifacts');
if (!url) { console.error('MDC_VIEWER_URL is not set'); process.exit(2); }
fs.mkdirSync(art, { recursive: true });

let failed = 0, passed = 0;
function check(name, ok, detail = '') {
  if (ok) passed++; else failed++;
  console.log(`${ok ? 'ok     ' : 'not ok '} ${name}${detail ? ` (${detail})` : ''}`);
}

const browser = await chromium.launch({
  executablePath: exe,
  args: ['--headless=new', '--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
    '--ignore-gpu-blocklist'],
});
const page = await browser.newPage({ viewport: { width: 1280, height: 1100 } });
const consoleErrors = [];
page.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
page.on('pageerror', (e) => consoleErrors.push(String(e)));

const V = (expr) => page.evaluate(`window.mdcViewer && (${expr})`);
const waitState = (states, ms) => page.waitForFunction((s) => window.mdcViewer && s.includes(window.mdcViewer.state), states, { timeout: ms });

// Pixels of the view canvas in each part colour (and non-background pixels), read back.
async function pixels() {
  return page.evaluate(() => {
    const src = document.getElementById('view');
    const c = document.createElement('canvas');
    c.width = src.width; c.height = src.height;
    const ctx = c.getContext('2d');
    ctx.drawImage(src, 0, 0);
    const d = ctx.getImageData(0, 0, c.width, c.height).data;
    const want = { a: [59, 130, 246], gap: [249, 115, 22], b: [34, 197, 94] };
    const n = { a: 0, gap: 0, b: 0, fg: 0, total: c.width * c.height };
    for (let i = 0; i < d.length; i += 4) {
      const r = d[i], g = d[i + 1], b = d[i + 2];
      if (Math.abs(r - 17) + Math.abs(g - 24) + Math.abs(b - 39) > 60) n.fg++;
      for (const [k, w] of Object.entries(want)) {
        // hue match, any shade (lighting darkens and brightens the cylinders)
        const s = r + g + b, ws = w[0] + w[1] + w[2];
        if (s > 60 && Math.abs(r / s - w[0] / ws) < 0.07 && Math.abs(g / s - w[1] / ws) < 0.07 && Math.abs(b / s - w[2] / ws) < 0.07) n[k]++;
      }
    }
    return n;
  });
}

// Moves the timeline and waits until the view has rendered at least two animation frames
// with the new pose (SwiftShader can take a few hundred ms per frame on a loaded machine).
async function scrubTo(f) {
  const before = await page.evaluate((v) => {
    const s = document.getElementById('scrub');
    s.value = v;
    s.dispatchEvent(new Event('input'));
    return window.mdcViewer.draws;
  }, f);
  await page.waitForFunction((b) => window.mdcViewer.draws >= b + 2, before, { timeout: 15000 });
}

try {
  const t0 = Date.now();
  await page.goto(url);
  await waitState(['ready', 'error'], 15000);
  const hello = await V('window.mdcViewer.hello');
  check('page loaded and greeted the server', (await V('window.mdcViewer.state')) === 'ready', hello ? `${hello.server}, model ${hello.model.name}` : 'no hello');
  const renderer = await V('window.mdcViewer.renderer');
  if (process.env.MDC_EXPECT_THREE) check('three.js renderer in use (vendored, WebGL)', renderer === 'three', `renderer ${renderer}`);
  else check('2D fallback renderer in use (three.js not vendored)', renderer === '2d', `renderer ${renderer}`);

  // --- before any transition: clip A plays as a preview, in clip A's colour
  await page.waitForFunction(() => window.mdcViewer.draws > 3, null, { timeout: 15000 });
  const pre = await pixels();
  const label0 = await page.textContent('#frame-label');
  check('clip A previewed before the first transition', (await V('mdcViewer.previewing')) && pre.a > 150 && /clip A preview/.test(label0),
    `${pre.a} blue px, label "${label0}"`);
  await page.screenshot({ path: path.join(art, 'viewer-preview.png'), fullPage: true });
  // the play button says what it is doing, and pausing stops the preview
  const playState = () => page.evaluate(() => { const b = document.getElementById('play'); return { s: b.dataset.state, t: b.textContent, p: window.mdcViewer.playing }; });
  const p0 = await playState();
  await page.click('#play');
  const p1 = await playState();
  const f1 = await page.textContent('#frame-label');
  await page.waitForTimeout(600);
  const f2 = await page.textContent('#frame-label');
  await page.click('#play');
  const p2 = await playState();
  await page.waitForTimeout(600);
  const f3 = await page.textContent('#frame-label');
  check('play button shows its state (playing -> paused -> playing)', p0.s === 'playing' && /Pause/.test(p0.t) && p1.s === 'paused' && /Play/.test(p1.t) && !p1.p && p2.s === 'playing' && p2.p,
    `${p0.t} / ${p1.t} / ${p2.t}`);
  check('paused preview stays on its frame, playing moves on', f1 === f2 && f3 !== f2, `${f1} | ${f2} | ${f3}`);
  // IMU panel: the ticked sensors, with an x/y/z legend; the empty message only with no ticks
  const imu0 = await V('({s: mdcViewer.imuSensorsPlotted, e: mdcViewer.imuEmptyText})');
  check('IMU panel lists the ticked sensors before a transition (no "No IMU sensors chosen.")', imu0.s.join() === 'pelvis,l_wrist' && imu0.e === null, JSON.stringify(imu0));
  const legend = await page.evaluate(() => {
    const c = document.getElementById('imu'), d = c.getContext('2d').getImageData(0, 0, c.width, 16).data;
    const n = { x: 0, y: 0, z: 0 };
    for (let i = 0; i < d.length; i += 4) {
      const [r, g, b] = [d[i], d[i + 1], d[i + 2]];
      if (r === 239 && g === 68 && b === 68) n.x++;
      if (r === 34 && g === 197 && b === 94) n.y++;
      if (r === 59 && g === 130 && b === 246) n.z++;
    }
    return n;
  });
  check('IMU panels have an x/y/z legend in the trace colours', legend.x >= 49 * 2 && legend.y >= 49 * 2 && legend.z >= 49 * 2, JSON.stringify(legend));
  await page.uncheck('#sensor-pelvis');
  await page.uncheck('#sensor-l_wrist');
  const imu1 = await V('mdcViewer.imuEmptyText');
  await page.check('#sensor-head');
  const imu2 = await V('({s: mdcViewer.imuSensorsPlotted, e: mdcViewer.imuEmptyText})');
  check('"No IMU sensors chosen." only while none is ticked', imu1 === 'No IMU sensors chosen.' && imu2.s.join() === 'head' && imu2.e === null, `${imu1} | ${JSON.stringify(imu2)}`);
  await page.uncheck('#sensor-head');
  await page.check('#sensor-pelvis');
  await page.check('#sensor-l_wrist');

  // --- a transition, binary encoding, two IMU sensors (the defaults); a fixed seed: the tiny
  // untrained model's gap can leave the view for some seeds
  await page.fill('#steps', '10');
  await page.fill('#seed', process.env.MDC_E2E_SEED || '3');
  await page.click('#go');
  await waitState(['done', 'error'], 30000);
  const st = await V('({s: mdcViewer.state, got: mdcViewer.framesReceived, want: mdcViewer.framesExpected, imu: mdcViewer.imuRows, err: mdcViewer.lastError, layout: mdcViewer.layout})');
  check('binary transition done', st.s === 'done', st.err ? `${st.err.code}: ${st.err.message}` : '');
  check('every frame arrived', st.got > 0 && st.got === st.want, `${st.got}/${st.want} frames, layout ${st.layout}`);
  check('IMU rows arrived for the chosen sensors', st.imu > 0, `${st.imu} rows`);
  await page.waitForTimeout(500);
  check('the view drew poses', (await V('mdcViewer.draws')) > 0, `${await V('mdcViewer.draws')} draws`);
  check('the IMU plot drew', (await V('mdcViewer.plotDraws')) > 0);
  const [la, lg] = st.layout;
  await scrubTo(la + Math.floor(lg / 2));
  const pg = await pixels();
  check('scrubbed to the gap: the skeleton is drawn in the transition colour', pg.gap > 150 && pg.gap > pg.a + pg.b,
    `${pg.gap} orange px, ${pg.a} blue, ${pg.b} green, ${pg.fg} non-background px of ${pg.total}`);
  await page.screenshot({ path: path.join(art, 'viewer-transition.png'), fullPage: true });
  await scrubTo(0);
  const pa = await pixels();
  check('scrubbed to frame 0: clip A\'s colour', pa.a > 150 && pa.a > pa.gap, `${pa.a} blue px, ${pa.gap} orange px`);
  await page.screenshot({ path: path.join(art, 'viewer-clip-a.png'), fullPage: true });
  await scrubTo(st.layout[0] + st.layout[1] + st.layout[2] - 1);
  const pb = await pixels();
  check('scrubbed to the last frame: clip B\'s colour', pb.b > 150 && pb.b > pb.gap, `${pb.b} green px`);

  // --- exports
  const bvh = await V('mdcViewer.exportText("bvh")');
  const csv = await V('mdcViewer.exportText("csv")');
  const imu = await V('mdcViewer.exportText("imu")');
  const total = st.layout.reduce((a, b) => a + b, 0);
  check('BVH export: 17-joint hierarchy with every frame', bvh && bvh.startsWith('HIERARCHY') && bvh.includes(`Frames: ${total}`));
  check('CSV export: header + one row per frame', csv && csv.trim().split('\n').length === total + 1 && csv.startsWith('frame,time,pelvis_x'));
  check('IMU CSV export: both sensors', imu && /time,pelvis_ax,.*l_wrist_gz/.test(imu));
  fs.writeFileSync(path.join(art, 'transition.bvh'), bvh || '');

  // --- upload the exported BVH as clip A (mapped by core: POST /v1/bvh, the mdc17 table)
  await page.selectOption('#src-a', 'file').catch(() => {});
  await page.setInputFiles('#file-a', { name: 'exported.bvh', mimeType: 'text/plain', buffer: Buffer.from(bvh || '') });
  await page.waitForFunction(() => mdcViewer.clips.a && mdcViewer.clips.a.source.startsWith('BVH'), null, { timeout: 5000 });
  const ca = await V('mdcViewer.clips.a');
  check('uploaded BVH parsed as clip A', ca.n === total, `${ca.n} frames, ${ca.source}`);

  // --- clip B sampled from the model, then a JSON-encoded transition between the two
  await page.selectOption('#src-b', 'model');
  await page.waitForFunction(() => mdcViewer.clips.b && mdcViewer.clips.b.source.startsWith('model'), null, { timeout: 20000 });
  check('clip B sampled from the model', true, (await V('mdcViewer.clips.b')).source);
  await page.selectOption('#encoding', 'json');
  await page.click('#go');
  await waitState(['done', 'error'], 30000);
  const sj = await V('({s: mdcViewer.state, got: mdcViewer.framesReceived, want: mdcViewer.framesExpected})');
  check('JSON transition from the uploaded clip to the model sample', sj.s === 'done' && sj.got === sj.want, `${sj.got}/${sj.want}`);

  // --- error path 1: a gap over the server's max_gap; the server's code and message in the page
  await page.fill('#gap', '5000');
  await page.click('#go');
  await waitState(['error'], 15000);
  const err = await V('mdcViewer.lastError');
  const shown = await page.textContent('#error');
  check('server error shown in the page', err && err.code === 'out_of_range' && shown.includes('out_of_range') && await page.isVisible('#error'), shown);
  check('the error names the field by its label, not its wire path', /^gap \(frames\): 5000 is out of range/.test(shown) && !shown.includes('complete.') &&
    await page.evaluate(() => document.getElementById('gap').classList.contains('invalid')), shown);
  await page.waitForTimeout(400);
  const cleared = await V('({sk: mdcViewer.skeletonShown, imu: mdcViewer.imuSensorsPlotted.length, got: mdcViewer.framesReceived, layout: mdcViewer.layout})');
  const status = await page.textContent('#progress-text');
  const pe = await pixels();
  check('an error clears the stale skeleton, plots and status', !cleared.sk && cleared.imu === 0 && cleared.got === 0 && cleared.layout === null &&
    status.startsWith('failed: gap (frames)') && !/done/.test(status) && pe.gap < 20 && pe.a < 20 && pe.b < 20,
    `${JSON.stringify(cleared)}, status "${status}", ${pe.gap}/${pe.a}/${pe.b} coloured px`);
  await page.screenshot({ path: path.join(art, 'viewer-error.png'), fullPage: true });

  // --- error path 2: a broken upload is refused with a message, nothing is sent
  await page.setInputFiles('#file-a', { name: 'broken.bvh', mimeType: 'text/plain', buffer: Buffer.from('HIERARCHY\nROOT x {\n') });
  await page.waitForFunction(() => mdcViewer.lastError && mdcViewer.lastError.code === 'bad_file', null, { timeout: 5000 });
  const brokenMsg = (await V('mdcViewer.lastError')).message || '';
  // core's parser says what is wrong (POST /v1/bvh answers 422 with it)
  check('broken BVH upload reported with core\'s reason', brokenMsg.includes('broken.bvh') && /end of file|expected/i.test(brokenMsg), brokenMsg);

  // --- a recovered run after the errors (the connection stays usable)
  await page.fill('#gap', '4');
  await page.click('#go');
  await waitState(['done', 'error'], 30000);
  check('the connection stays usable after errors', (await V('mdcViewer.state')) === 'done');
  await scrubTo(1);
  await page.screenshot({ path: path.join(art, 'viewer.png'), fullPage: true });

  // --- both clips one BVH rig (minor 3): the transition on that rig, exported in its hierarchy
  if ((hello.minor ?? 0) >= 3) {
    const here = path.dirname(new URL(import.meta.url).pathname);
    // mixamo.bvh at 50 Hz (the model rate), so the context rows come back as sent
    const src = fs.readFileSync(path.join(here, '../data/rigs/mixamo.bvh'), 'utf8').replace(/Frame Time:\s*[0-9.]+/, 'Frame Time: 0.02');
    await page.selectOption('#encoding', 'binary');
    await page.fill('#gap', '6');
    for (const w of ['a', 'b']) {
      await page.setInputFiles(`#file-${w}`, { name: `mixamo-${w}.bvh`, mimeType: 'text/plain', buffer: Buffer.from(src) });
      await page.waitForFunction((x) => mdcViewer.clips[x] && mdcViewer.clips[x].source.startsWith('BVH') && mdcViewer.clips[x].n === 40, w, { timeout: 10000 });
    }
    await page.click('#go');
    await waitState(['done', 'error'], 60000);
    const rs = await V('({s: mdcViewer.state, rig: mdcViewer.rigMode, reply: mdcViewer.rigReply, err: mdcViewer.lastError, layout: mdcViewer.layout})');
    check('two uploads on one BVH rig: the transition ran on that rig', rs.s === 'done' && rs.rig && rs.reply && rs.reply.joints.length === 35,
      rs.err ? `${rs.err.code}: ${rs.err.message}` : `${rs.reply && rs.reply.joints.length} joints, ${rs.reply && rs.reply.family}, layout ${rs.layout}`);
    const out = await V('mdcViewer.exportText("bvh")');
    fs.writeFileSync(path.join(art, 'transition-rig.bvh'), out || '');
    const hier = src.slice(0, src.indexOf('MOTION'));
    const total = rs.layout ? rs.layout.reduce((x, y) => x + y, 0) : -1;
    const rows = out ? out.slice(out.indexOf('Frame Time:')).trim().split('\n').slice(1).map((l) => l.trim().split(/\s+/).map(Number)) : [];
    const srcRows = src.slice(src.indexOf('Frame Time:')).trim().split('\n').slice(1).map((l) => l.trim().split(/\s+/).map(Number));
    // output frame 0 is clip A's frame 40 - layout[0]: the same channel values (to float32 and Euler round trips)
    let worst = Infinity;
    if (rows.length && rs.layout) {
      const a0 = srcRows[40 - rs.layout[0]];
      worst = Math.max(...rows[0].map((v, i) => { const d = Math.abs(v - a0[i]) % 360; return Math.min(d, 360 - d); }));
    }
    check('Export BVH on the uploaded rig: its own hierarchy, every frame, clip A\'s rows where it is copied', out && out.startsWith(hier.trimEnd()) &&
      out.includes(`Frames: ${total}`) && rows.length === total && rows.every((r) => r.length === srcRows[0].length) && worst < 0.01,
      `${rows.length} rows of ${rows[0] ? rows[0].length : 0} channels, worst difference at frame 0 ${worst.toExponential(2)} (degrees or cm)`);
    // and it reads back as a clip (the page's parser and the server's mapping)
    await page.evaluate((t) => mdcViewer.loadClipText('a', t, 'transition-rig.bvh'), out);
    const back = await V('mdcViewer.clips.a');
    check('the exported rig BVH loads back as a clip', back && back.n === total, back && `${back.n} frames, ${back.source}`);
  } else {
    // this repository's mdcd speaks minor 3: an older minor here is a regression, not a skip
    check('the server speaks minor 3 (rigs)', false, `minor ${hello.minor}`);
  }

  // --- 800 px wide: the sidebar folds behind the Settings button, the view takes the width
  await page.setViewportSize({ width: 800, height: 1000 });
  await page.waitForTimeout(300);
  const narrow = await page.evaluate(() => ({ aside: getComputedStyle(document.getElementById('sidebar')).display, view: document.getElementById('view').getBoundingClientRect().width }));
  const toggleShown = await page.isVisible('#sidebar-toggle');
  await page.screenshot({ path: path.join(art, 'viewer-800.png'), fullPage: true });
  await page.click('#sidebar-toggle');
  const opened = await page.isVisible('#sidebar');
  await page.screenshot({ path: path.join(art, 'viewer-800-open.png'), fullPage: true });
  await page.click('#sidebar-toggle');
  check('at 800 px the sidebar collapses behind a button and opens on click', narrow.aside === 'none' && narrow.view > 700 && toggleShown && opened,
    `sidebar ${narrow.aside}, view ${narrow.view} px wide, opened ${opened}`);
  await page.setViewportSize({ width: 1280, height: 1100 });
  check('the Settings button is hidden on a wide window', !(await page.isVisible('#sidebar-toggle')));
  // without the vendored three.js the page's import of it fails (404) by design: the fallback
  // The broken BVH upload's 422 from POST /v1/bvh is the refusal the page shows, logged by the
  // browser as a failed resource load; anything else counts.
  const expected = (e) => /Failed to load resource: .* status of 422/.test(e);
  const errs = (process.env.MDC_EXPECT_THREE ? consoleErrors : consoleErrors.filter((e) => !/404/.test(e)))
    .filter((e) => !expected(e));
  check('no JavaScript errors in the console', errs.length === 0, errs.slice(0, 3).join(' | '));
  console.log(`e2e: ${((Date.now() - t0) / 1000).toFixed(1)} s; screenshots in ${art}`);
} catch (e) {
  failed++;
  console.log(`not ok  unexpected failure: ${e.message.split('\n')[0]}`);
  await page.screenshot({ path: path.join(art, 'viewer-failure.png'), fullPage: true }).catch(() => {});
  if (consoleErrors.length) console.log(`console: ${consoleErrors.join(' | ')}`);
} finally {
  await browser.close();
}
console.log(`${passed} passed, ${failed} failed`);
process.exit(failed ? 1 : 0);
