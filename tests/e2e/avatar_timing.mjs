// avatar_timing.mjs - the time from `complete` to the first rotation frame in the browser, as
// the client library measures it (stream.timing.firstRotationMs), on the live avatar page:
//
//   MDC_VIEWER_URL=http://127.0.0.1:PORT/ node avatar_timing.mjs [reps]
//
// For 20 and 100 sampler steps, plays the transition `reps` times (default 5) and prints the
// median and the minimum. A measurement, not a test: start mdcd with the bundled model.
import { chromium } from 'playwright-core';

const base = process.env.MDC_VIEWER_URL, reps = +(process.argv[2] || 5);
if (!base) { console.error('MDC_VIEWER_URL is not set'); process.exit(2); }
const browser = await chromium.launch({ executablePath: process.env.MDC_CHROMIUM || '/usr/bin/chromium',
  args: ['--headless=new', '--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist'] });
const page = await browser.newPage({ viewport: { width: 1000, height: 700 } });
await page.goto(new URL('avatar.html', base).href);
await page.waitForFunction(() => window.mdcAvatar && ['ready', 'error'].includes(window.mdcAvatar.state), null, { timeout: 20000 });
const hello = await page.evaluate(() => window.mdcAvatar.hello);
console.log(`${hello.server}, model ${hello.model.name}, rig ${await page.evaluate(() => window.mdcAvatar.rig.joints.length)} joints, gap ${await page.inputValue('#gap')}`);
for (const steps of [20, 100]) {
  await page.fill('#steps', String(steps));
  const v = [];
  for (let r = 0; r < reps; r++) {
    const prev = await page.evaluate(() => (window.mdcAvatar.timing ? window.mdcAvatar.timing.sentAt : null));
    await page.click('#go');
    await page.waitForFunction((p) => window.mdcAvatar.state === 'playing' && window.mdcAvatar.timing && window.mdcAvatar.timing.sentAt !== p, prev, { timeout: 120000 });
    v.push(await page.evaluate(() => window.mdcAvatar.timing.firstRotationMs));
  }
  const s = [...v].sort((a, b) => a - b);
  console.log(`first rotation frame in the browser, ${steps} steps: median ${s[Math.floor(s.length / 2)].toFixed(1)} ms, min ${s[0].toFixed(1)} ms of ${reps}; ${v.map((x) => x.toFixed(0)).join(' ')}`);
}
await browser.close();
