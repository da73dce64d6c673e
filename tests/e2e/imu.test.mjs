// imu.test.mjs - the viewer's IMU plots of a transition between two real clips, served by a
// real mdcd with the bundled model (tests/cli/e2e_imu.sh starts it):
//
//   MDC_VIEWER_URL=http://127.0.0.1:PORT/ MDC_CLIP_A=a.json MDC_CLIP_B=b.json node imu.test.mjs
//
// Uploads the two clips (JSON at the model rate), asks for a 90-frame transition with pelvis,
// head, left wrist and right ankle sensors at 100 Hz, waits for every IMU row, and checks the
// IMU the page plots (its own IMU CSV export): no end spikes (pelvis and head: the largest |a|
// in the first and last 100 ms at most 1.2x the interior 99th percentile; every sensor: at
// most 3x, |w| at most 3x + 2 rad/s), and no jitter in the clip parts (the roughness - RMS
// second difference, which weights the content above the model's band limit - at most 10x the
// generated part's: the clips keep their real 3.8-6 Hz content; raw derivatives give 40-100x).
// Printed, not checked: the spread (standard deviation) of |a| and |w| in the clip parts
// against the generated part (3x either way), which measures the generated motion itself (the
// bundled model's head turns about 3x as fast as the clips': docs/RESULTS.md). Seed 1, 20 steps. Screenshot: $MDC_E2E_ARTIFACTS/viewer-imu-real.png.
import { chromium } from 'playwright-core';
import fs from 'node:fs';
import path from 'node:path';

const url = process.env.MDC_VIEWER_URL;
const exe = process.env.MDC_CHROMIUM || '/usr/bin/chromium';
const art = process.env.MDC_E2E_ARTIFACTS || path.join(path.dirname(new URL(import.meta.url).pathname), 'artifacts');
const clipA = process.env.MDC_CLIP_A, clipB = process.env.MDC_CLIP_B;
if (!url || !clipA || !clipB) { console.error('MDC_VIEWER_URL, MDC_CLIP_A and MDC_CLIP_B must be set'); process.exit(2); }
fs.mkdirSync(art, { recursive: true });

let failed = 0, passed = 0;
function check(name, ok, detail = '') {
  if (ok) passed++; else failed++;
  console.log(`${ok ? 'ok     ' : 'not ok '} ${name}${detail ? ` (${detail})` : ''}`);
}
const pct = (v, q) => {
  const s = [...v].sort((a, b) => a - b), i = q * (s.length - 1), lo = Math.floor(i), hi = Math.min(lo + 1, s.length - 1);
  return s[lo] + (s[hi] - s[lo]) * (i - lo);
};
const sd = (v) => {
  const m = v.reduce((x, y) => x + y, 0) / v.length;
  return Math.sqrt(v.reduce((x, y) => x + (y - m) ** 2, 0) / v.length);
};
const rough = (v) => {
  let s = 0;
  for (let i = 1; i + 1 < v.length; i++) s += (v[i + 1] - 2 * v[i] + v[i - 1]) ** 2;
  return Math.sqrt(s / Math.max(1, v.length - 2));
};

const browser = await chromium.launch({
  executablePath: exe,
  args: ['--headless=new', '--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist'],
});
const page = await browser.newPage({ viewport: { width: 1280, height: 1300 } });
const consoleErrors = [];
page.on('pageerror', (e) => consoleErrors.push(String(e)));
const V = (expr) => page.evaluate(`window.mdcViewer && (${expr})`);
const waitState = (states, ms) => page.waitForFunction((s) => window.mdcViewer && s.includes(window.mdcViewer.state), states, { timeout: ms });

try {
  await page.goto(url);
  await waitState(['ready', 'error'], 15000);
  check('page loaded', (await V('window.mdcViewer.state')) === 'ready');
  for (const [side, file] of [['a', clipA], ['b', clipB]]) {
    await page.selectOption(`#src-${side}`, 'file').catch(() => {});
    await page.setInputFiles(`#file-${side}`, { name: path.basename(file), mimeType: 'application/json', buffer: fs.readFileSync(file) });
    await page.waitForFunction((s) => (mdcViewer.clips[s] && mdcViewer.clips[s].source.startsWith('JSON')) || mdcViewer.lastError, side, { timeout: 10000 })
      .catch(async () => { throw new Error(`clip ${side}: ${JSON.stringify(await V(`({c: mdcViewer.clips.${side} && mdcViewer.clips.${side}.source, e: mdcViewer.lastError})`))}`); });
    const le = await V('mdcViewer.lastError');
    if (le) throw new Error(`clip ${side}: ${le.code}: ${le.message}`);
  }
  check('two real clips uploaded', true, `A ${(await V('mdcViewer.clips.a')).n} frames, B ${(await V('mdcViewer.clips.b')).n} frames`);
  for (const j of ['pelvis', 'head', 'l_wrist', 'r_ankle']) await page.check(`#sensor-${j}`);
  await page.fill('#imu-rate', '100');
  await page.fill('#gap', '90');
  await page.fill('#steps', '20');
  await page.fill('#seed', '1');
  await page.click('#go');
  await waitState(['done', 'error'], 60000);
  const st = await V('({s: mdcViewer.state, imu: mdcViewer.imuRows, layout: mdcViewer.layout, err: mdcViewer.lastError})');
  check('transition done with IMU rows', st.s === 'done' && st.imu > 0, st.err ? `${st.err.code}: ${st.err.message}` : `${st.imu} rows, layout ${st.layout}`);
  await page.waitForTimeout(300);
  await page.locator('#imu').scrollIntoViewIfNeeded();
  await page.screenshot({ path: path.join(art, 'viewer-imu-real.png'), fullPage: true });
  const csv = await V('mdcViewer.exportText("imu")');
  const lines = csv.split('\n').filter((l) => l && !l.startsWith('#'));
  const head = lines[0].split(','), rows = lines.slice(1).map((l) => l.split(',').map(Number));
  const rate = 1 / (rows[1][0] - rows[0][0]);
  const [la, lg] = st.layout, mrate = 50;
  const k0 = Math.ceil((la / mrate) * rate), k1 = Math.ceil(((la + lg) / mrate) * rate);
  const e = Math.round(0.1 * rate);
  for (const s of ['pelvis', 'head', 'l_wrist', 'r_ankle']) {
    const ia = head.indexOf(`${s}_ax`), ig = head.indexOf(`${s}_gx`);
    const mag = (i) => rows.map((r) => Math.hypot(r[i], r[i + 1], r[i + 2]));
    const a = mag(ia), w = mag(ig);
    for (const [name, v, slack] of [['|a|', a, 0], ['|w|', w, 2]]) {
      const ends = Math.max(...v.slice(0, e), ...v.slice(-e)), inner = pct(v.slice(e, -e), 0.99);
      const strict = (s === 'pelvis' || s === 'head') && name === '|a|';
      check(`${s} ${name}: no end spike`, strict ? ends <= 1.2 * inner : ends <= 3 * inner + slack,
        `ends max ${ends.toFixed(2)}, interior p99 ${inner.toFixed(2)}, bound ${strict ? '1.2x' : '3x'}`);
    }
    // the spread of |a| and |w| (their content lies below the model's band limit) in the clip
    // parts against the generated part, and the roughness (the jitter signature)
    const clipsOf = (v) => [...v.slice(0, k0), ...v.slice(k1)], genOf = (v) => v.slice(k0, k1);
    for (const [name, v] of [['|a|', a], ['|w|', w]]) {
      const sc = sd(clipsOf(v)), sg = sd(genOf(v)), rc = rough(clipsOf(v)), rg = rough(genOf(v));
      check(`${s} ${name}: no jitter in the clip parts`, rc <= 10 * rg + 0.05,
        `roughness clips ${rc.toFixed(3)}, generated ${rg.toFixed(3)} (10x)`);
      const same = sc <= 3 * sg && sg <= 3 * sc;
      console.log(`${same ? '        ' : 'NOT MET '} ${s} ${name} spread: clips ${sc.toFixed(3)}, generated ${sg.toFixed(3)} (3x either way)`);
    }
  }
  check('no JavaScript errors', consoleErrors.length === 0, consoleErrors.slice(0, 2).join(' | '));
} catch (err) {
  failed++;
  console.log(`not ok  unexpected failure: ${err.message.split('\n')[0]}`);
  await page.screenshot({ path: path.join(art, 'viewer-imu-failure.png'), fullPage: true }).catch(() => {});
} finally {
  await browser.close();
}
console.log(`${passed} passed, ${failed} failed; screenshot in ${art}`);
process.exit(failed ? 1 : 0);
