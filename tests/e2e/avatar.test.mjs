// avatar.test.mjs - the live avatar page (clients/web/avatar.html) served by a real mdcd:
//
//   MDC_VIEWER_URL=http://127.0.0.1:PORT/ node avatar.test.mjs
//
// Checks that the skinned character drew (pixels in the skin colour, read back from the WebGL
// canvas), that its bone rotations change while clip A plays, and, on a server that speaks
// minor 3 (rigs and rotations): that the rig was declared and mapped, that the transition came
// back as rotations and played on the mesh (the phases clip A -> transition -> clip B, the bones
// moving during the transition), that the hand-overs show no pop (the largest bone rotation
// change between shown frames where the page switches from clip A to the output and from the
// output to clip B at most 3x the clips' own 95th percentile; with the bundled model,
// MDC_AVATAR_TRAINED=1, also at the two generated seams), and an error path (a gap over the server's limit: the message names
// the field by its label and the page keeps working). On an older server the page must say
// that it needs minor 3; the rotation checks are then reported as skipped, never passed.
// Screenshots: $MDC_E2E_ARTIFACTS (default tests/e2e/artifacts/) avatar-*.png.
import { chromium } from 'playwright-core';
import fs from 'node:fs';
import path from 'node:path';

const base = process.env.MDC_VIEWER_URL;
const exe = process.env.MDC_CHROMIUM || '/usr/bin/chromium';
const art = process.env.MDC_E2E_ARTIFACTS || path.join(path.dirname(new URL(import.meta.url).pathname), 'artifacts');
if (!base) { console.error('MDC_VIEWER_URL is not set'); process.exit(2); }
fs.mkdirSync(art, { recursive: true });

let failed = 0, passed = 0, skipped = 0;
function check(name, ok, detail = '') {
  if (ok) passed++; else failed++;
  console.log(`${ok ? 'ok     ' : 'not ok '} ${name}${detail ? ` (${detail})` : ''}`);
}
const skippedNames = [];
function skip(name, why) { skipped++; skippedNames.push(name); console.log(`skip    ${name} (${why})`); }

const browser = await chromium.launch({
  executablePath: exe,
  args: ['--headless=new', '--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist'],
});
const page = await browser.newPage({ viewport: { width: 1280, height: 900 } });
const consoleErrors = [];
page.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
page.on('pageerror', (e) => consoleErrors.push(String(e)));
const A = (expr) => page.evaluate(`window.mdcAvatar && (${expr})`);

// Skin-coloured pixels (#e4a672, any shade) of the view canvas.
async function skin() {
  return page.evaluate(() => {
    const src = document.getElementById('view');
    const c = document.createElement('canvas');
    c.width = src.width; c.height = src.height;
    const ctx = c.getContext('2d');
    ctx.drawImage(src, 0, 0);
    const d = ctx.getImageData(0, 0, c.width, c.height).data, w = [228, 166, 114], ws = w[0] + w[1] + w[2];
    let n = 0;
    for (let i = 0; i < d.length; i += 4) {
      const s = d[i] + d[i + 1] + d[i + 2];
      if (s > 90 && Math.abs(d[i] / s - w[0] / ws) < 0.05 && Math.abs(d[i + 1] / s - w[1] / ws) < 0.05 && Math.abs(d[i + 2] / s - w[2] / ws) < 0.05) n++;
    }
    return { n, total: c.width * c.height };
  });
}

try {
  await page.goto(new URL('avatar.html', base).href);
  await page.waitForFunction(() => window.mdcAvatar && ['ready', 'error'].includes(window.mdcAvatar.state) && window.mdcAvatar.draws > 5, null, { timeout: 20000 });
  const hello = await A('mdcAvatar.hello');
  check('page loaded and greeted the server', !!hello, hello ? `${hello.server}, minor ${hello.minor}` : 'no hello');
  const px = await skin();
  check('the skinned mesh drew (skin-coloured pixels)', px.n > 2000, `${px.n} of ${px.total} px`);
  // two poses 0.5 s apart: the largest change of any bone's rotation between them
  const turn = (p, q) => Math.max(...p.map((a, i) => 2 * Math.acos(Math.min(1, Math.abs(a[0] * q[i][0] + a[1] * q[i][1] + a[2] * q[i][2] + a[3] * q[i][3])))));
  const q0 = await A('mdcAvatar.pose()');
  await page.waitForTimeout(500);
  const q1 = await A('mdcAvatar.pose()');
  const c1 = await A('({n: mdcAvatar.bonesChanged(), phase: mdcAvatar.phase})');
  const moved = turn(q0, q1);
  check('bone rotations change while clip A plays on the mesh', moved > 0.1 && c1.n >= 10 && /clip A/.test(c1.phase),
    `largest bone turn in 0.5 s ${moved.toFixed(2)} rad, ${c1.n} bones away from the bind pose, ${c1.phase}`);
  await page.screenshot({ path: path.join(art, 'avatar-clip-a.png') });

  if (!hello || (hello.minor ?? 0) < 3) {
    const err = await A('mdcAvatar.lastError');
    check('an older server: the page says the avatar needs minor 3', err && err.code === 'unsupported' && /minor 3/.test(err.message) && await page.isVisible('#error'), err && err.message);
    for (const n of ['rig declared and mapped', 'transition played as rotations on the mesh', 'no pop at the junctions', 'error path: gap over the limit'])
      skip(n, `the server speaks minor ${hello ? hello.minor : '?'}; rigs and rotations need minor 3`);
  } else {
    const rig = await A('mdcAvatar.rig');
    check('rig declared and mapped by the server', rig && rig.joints.length === 23 && rig.mapping.length === 17, rig ? `${rig.joints.length} joints, ${rig.family}, unmapped ${rig.unmapped.join(' ')}` : 'no rig');
    await page.fill('#gap', '30');
    await page.fill('#steps', '8');
    await page.click('#go');
    await page.waitForFunction(() => ['playing', 'error'].includes(window.mdcAvatar.state), null, { timeout: 60000 });
    const st = await A('({s: mdcAvatar.state, e: mdcAvatar.lastError, seams: mdcAvatar.seams, layout: mdcAvatar.layout, timing: mdcAvatar.timing})');
    check('transition came back as rotations', st.s === 'playing' && st.layout && st.layout[1] === 30, st.e ? `${st.e.code}: ${st.e.message}` : `layout ${st.layout}, first rotation frame ${st.timing && st.timing.firstRotationMs?.toFixed(0)} ms`);
    const phases = new Set();
    let inGap = null;
    for (let k = 0; k < 200 && !phases.has('clip B'); k++) {
      const p = await A('({phase: mdcAvatar.phase, pose: mdcAvatar.pose()})');
      phases.add(p.phase);
      if (p.phase === 'transition' && !inGap) {
        inGap = p;
        // three more drawn frames (SwiftShader on a loaded machine draws a few per second)
        const d0 = await A('mdcAvatar.draws');
        await page.waitForFunction((d) => window.mdcAvatar.draws >= d + 3, d0, { timeout: 10000 });
        inGap.turn = turn(p.pose, await A('mdcAvatar.pose()'));
        const g = await skin();
        inGap.px = g.n;
        await page.screenshot({ path: path.join(art, 'avatar-transition.png') });
      }
      await page.waitForTimeout(60);
    }
    check('transition played on the skinned mesh, then clip B', inGap && inGap.px > 2000 && inGap.turn > 0.02 && phases.has('clip B'),
      `phases ${[...phases].join(' > ')}${inGap ? `, ${inGap.px} skin px and a ${inGap.turn.toFixed(2)} rad bone turn over 3 drawn frames from the transition's start` : ''}`);
    await page.screenshot({ path: path.join(art, 'avatar-clip-b.png') });
    const sm = st.seams;
    const figs = sm ? `A->out ${sm.clipToOutput.toFixed(2)}, out->B ${sm.outputToClip.toFixed(2)}, generated entry ${sm.entry.toFixed(2)}, exit ${sm.exit.toFixed(2)} deg; the clips' own p95 ${sm.clipP95.toFixed(2)} deg` : 'no figures';
    check('no pop where playback hands over (A -> output -> B)', sm && sm.handover <= 3 * sm.clipP95, figs);
    if (process.env.MDC_AVATAR_TRAINED) check('the bundled model\'s seams on the mesh: at most 3x the clips\' own p95', sm && Math.max(sm.entry, sm.exit) <= 3 * sm.clipP95, figs);
    else skip('generated seams on the mesh', 'an untrained model (set MDC_AVATAR_TRAINED=1 with the bundled model)');
    // error path: a gap over the limit, named by its label; the page keeps working
    await page.fill('#gap', String(hello.limits.max_gap + 1));
    await page.click('#go');
    await page.waitForFunction(() => window.mdcAvatar.state === 'error', null, { timeout: 20000 });
    const shown = await page.textContent('#error');
    check('error path: a gap over the limit is shown with the field\'s label', /^gap \(frames\): .*out of range/.test(shown) && /out_of_range/.test(shown), shown);
    await page.screenshot({ path: path.join(art, 'avatar-error.png') });
    await page.fill('#gap', '10');
    await page.click('#go');
    await page.waitForFunction(() => ['playing', 'error'].includes(window.mdcAvatar.state), null, { timeout: 60000 });
    check('the page works again after the error', (await A('mdcAvatar.state')) === 'playing');
  }
  // narrow window: the settings fold behind a button, as in the viewer
  await page.setViewportSize({ width: 800, height: 900 });
  await page.waitForTimeout(300);
  const folded = !(await page.isVisible('#sidebar')) && await page.isVisible('#sidebar-toggle');
  await page.click('#sidebar-toggle');
  const opened = await page.isVisible('#gap');
  await page.screenshot({ path: path.join(art, 'avatar-800-open.png') });
  check('at 800 px the settings fold behind a button and open on click', folded && opened);
  check('no JavaScript errors in the console', consoleErrors.length === 0, consoleErrors.slice(0, 3).join(' | '));
} catch (e) {
  failed++;
  console.log(`not ok  unexpected failure: ${e.message.split('\n')[0]}`);
  await page.screenshot({ path: path.join(art, 'avatar-failure.png') }).catch(() => {});
  if (consoleErrors.length) console.log(`console: ${consoleErrors.join(' | ')}`);
} finally {
  await browser.close();
}
console.log(`${passed} passed, ${failed} failed, ${skipped} skipped`);
// the skip line .ci/run collects (tests/testutil.h's form): skipped checks are counted, not passed
if (skipped) console.log(`skipped ${skipped} of ${passed + failed + skipped} cases: ${skippedNames.join(', ')}`);
process.exit(failed ? 1 : 0);
