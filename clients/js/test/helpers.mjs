// helpers.mjs - what the tests share: the server URL from tests/cli/js_client.sh, the `ws`
// constructor, and a synthetic walking clip (17 joints, metres, +Y up, facing +Z), the same
// figure as tests/cli/stream.sh's gen_clip.
import WebSocket from 'ws';
import { MdcClient } from '../src/index.js';

export const URL_ = process.env.MDC_URL || '';
export const skipNoServer = URL_ ? false : 'MDC_URL is not set (run tests/cli/js_client.sh)';
export { WebSocket };

const REST = [0, 0.90, 0, -0.13, 0.90, 0, -0.13, 0.50, 0, -0.13, 0.08, 0, 0.13, 0.90, 0, 0.13, 0.50, 0,
  0.13, 0.08, 0, 0, 1.10, 0, 0, 1.35, 0, 0, 1.50, 0.05, 0, 1.65, 0, 0.18, 1.35, 0, 0.20, 1.10, 0,
  0.22, 0.85, 0, -0.18, 1.35, 0, -0.20, 1.10, 0, -0.22, 0.85, 0];

/** n frames at 50 Hz starting at time t0, walking at `speed` m/s along +Z. */
export function walk(n, t0 = 0, speed = 1.2) {
  const frames = [];
  for (let i = 0; i < n; i++) {
    const t = t0 + i / 50, s = 0.15 * Math.sin(2 * Math.PI * 1.5 * t), f = [];
    for (let j = 0; j < 17; j++) {
      let z = REST[j * 3 + 2] + speed * t;
      if (j === 2) z += s; if (j === 3) z += 2 * s; if (j === 5) z -= s; if (j === 6) z -= 2 * s;
      if (j === 13) z += s; if (j === 16) z -= s;
      f.push([REST[j * 3], REST[j * 3 + 1], +z.toFixed(5)]);
    }
    frames.push(f);
  }
  return { frames, rate: 50 };
}

export function client(opts = {}) {
  return new MdcClient(URL_, { WebSocket, retries: 1, retryDelayMs: 50, ...opts });
}
