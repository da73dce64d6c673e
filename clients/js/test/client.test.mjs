// The client against a real mdcd (tests/cli/js_client.sh starts it on 127.0.0.1 with a small
// model and sets MDC_URL): hello, a binary and a JSON transition (same seed, same values),
// progress, timing, compose, collect(), the server's error codes with their paths, cancel
// (explicit and by leaving a for-await loop), the connection staying usable after errors,
// a refused connection with bounded retry, a reconnect after a dropped connection, keepalive.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import net from 'node:net';
import { MdcClient, MdcError, MdcConnectionError } from '../src/index.js';
import { URL_, WebSocket, client, skipNoServer, walk } from './helpers.mjs';

const opt = { skip: skipNoServer, timeout: 60000 };

function request(hello, extra = {}) {
  const his = hello.model.his, fut = hello.model.fut;
  return { clip_a: walk(his + 5, 0), clip_b: walk(fut + 5, 3), gap: 12, steps: 4, seed: 5, ...extra };
}

test('hello, then a binary transition streamed with progress, frames and timing', opt, async () => {
  const c = client();
  const hello = await c.connect();
  assert.equal(hello.type, 'hello');
  assert.ok(hello.model.his > 0 && hello.rate > 0, 'hello carries the model context and rate');
  const s = c.complete(request(hello, { encoding: 'binary', imu: [{ joint: 'l_wrist' }] }));
  const progress = [];
  let accepted = null;
  s.on('progress', (p) => progress.push(p.step)).on('accepted', (a) => { accepted = a; });
  let frames = 0, imuRows = 0, chunks = 0, lastEnd = 0;
  for await (const ch of s) {
    if (ch.type === 'frames') {
      assert.equal(ch.first, lastEnd, 'frames arrive in order without holes');
      assert.equal(ch.data.length, ch.count * 51);
      lastEnd = ch.first + ch.count;
      frames += ch.count;
      chunks++;
    } else if (ch.type === 'imu') {
      assert.equal(ch.name, 'l_wrist');
      imuRows += ch.count;
    }
  }
  const done = await s.done;
  assert.ok(accepted && accepted.handle >= 1);
  assert.equal(frames, done.frames, `${frames} frames streamed, done says ${done.frames}`);
  assert.equal(done.layout[1], 12);
  assert.ok(imuRows > 0, `${imuRows} IMU rows`);
  assert.ok(progress.length >= 1, `progress steps ${progress}`);
  assert.ok(s.timing.firstFrameMs > 0 && s.timing.firstFrameMs <= s.timing.doneMs, JSON.stringify(s.timing));
  console.log(`# binary: ${frames} frames in ${chunks} chunks, ${imuRows} IMU rows, first frame ${s.timing.firstFrameMs.toFixed(1)} ms, done ${s.timing.doneMs.toFixed(1)} ms`);
  c.close();
});

test('JSON and binary encodings give the same values for the same seed; collect()', opt, async () => {
  const c = client();
  const hello = await c.connect();
  const [a, b] = await Promise.all([
    c.complete(request(hello, { encoding: 'json', seed: 11 })).collect(),
    c.complete(request(hello, { encoding: 'binary', seed: 11 })).collect(),
  ]);
  assert.equal(a.samples[0].length, a.frames * 51);
  let worst = 0;
  for (let i = 0; i < a.samples[0].length; i++) worst = Math.max(worst, Math.abs(a.samples[0][i] - b.samples[0][i]));
  console.log(`# json vs binary: ${a.samples[0].length} values, worst difference ${worst}`);
  assert.equal(worst, 0);
  c.close();
});

test('compose: three clips, two junctions, frames for the whole sequence', opt, async () => {
  const c = client();
  const hello = await c.connect();
  const n = hello.model.his + hello.model.fut + 2;
  const r = await c.compose({ clips: [walk(n, 0), walk(n, 4), walk(n, 8)], gaps: [6, 9], steps: 3, seed: 1, encoding: 'binary' }).collect();
  assert.equal(r.layout.length, 5);
  assert.equal(r.layout[1], 6);
  assert.equal(r.layout[3], 9);
  assert.equal(r.samples[0].length, r.frames * 51);
  c.close();
});

test('server error codes come back as MdcError with code, id and path; the connection stays usable', opt, async () => {
  const c = client();
  const hello = await c.connect();
  const big = c.complete(request(hello, { id: 'too-big', gap: hello.limits.max_gap + 1 }));
  await assert.rejects(big.done, (e) => e instanceof MdcError && e.code === 'out_of_range' && e.id === 'too-big' && e.path === 'complete.gap');
  const typo = c.complete({ ...request(hello), step: 3 });
  await assert.rejects(typo.done, (e) => e.code === 'bad_field' && /step/.test(e.message));
  const missing = c.complete({ clip_a: walk(30), clip_b: walk(30) });
  await assert.rejects(missing.done, (e) => e.code === 'missing_field' && e.path === 'complete.gap');
  const joints = c.complete({ clip_a: { frames: [[[0, 0, 0]]] }, clip_b: walk(30), gap: 5 });
  await assert.rejects(joints.done, (e) => e.code === 'bad_field' && /17 joints/.test(e.message));
  // the iterator throws the same error
  await assert.rejects(async () => { for await (const _ of c.complete(request(hello, { steps: 0 }))) { /* none */ } },
    (e) => e.code === 'out_of_range' && e.path === 'complete.steps');
  await assert.rejects(c.status('nobody'), (e) => e.code === 'unknown_id');
  // refused here, before sending
  assert.throws(() => c.complete({ ...request(hello), id: 'bad id!' }), (e) => e.code === 'bad_request' && /complete\.id/.test(e.message));
  assert.throws(() => c.complete(null), (e) => e.code === 'bad_request');
  const done = await c.complete(request(hello)).done;
  assert.equal(done.type, 'done', 'the connection is usable after the errors');
  assert.ok(c.connected);
  c.close();
});

test('duplicate id in flight is refused at once', opt, async () => {
  const c = client();
  const hello = await c.connect();
  const s = c.complete(request(hello, { id: 'twice', steps: 50 }));
  assert.throws(() => c.complete(request(hello, { id: 'twice' })), (e) => e.code === 'duplicate_id');
  await s.done;
  c.close();
});

test('cancel: the request ends with code cancelled, and the server says so', opt, async () => {
  const c = client();
  const hello = await c.connect();
  const s = c.complete(request(hello, { steps: hello.limits.max_steps, gap: 200, samples: 4 }));
  s.on('accepted', () => s.cancel());
  const t0 = performance.now();
  await assert.rejects(s.done, (e) => e instanceof MdcError && e.code === 'cancelled' && e.id === s.id);
  const ms = performance.now() - t0;
  assert.ok(s.accepted, 'it was accepted before the cancel');
  assert.equal(s.timing.firstFrameMs, null, 'no generated frame after the cancel');
  console.log(`# cancel: ended ${ms.toFixed(0)} ms after sending (${hello.limits.max_steps} steps asked)`);
  // leaving a for-await loop early cancels too: a compose streams clip 0 before it samples
  const n = hello.model.his + hello.model.fut + 2;
  const s2 = c.compose({ clips: [walk(n, 0), walk(n, 4)], gaps: 200, steps: hello.limits.max_steps, samples: 4, encoding: 'binary' });
  let first = null;
  for await (const ch of s2) { if (ch.type === 'frames') { first = ch; break; } }
  assert.equal(first.first, 0, 'clip 0 came before the sampling');
  await assert.rejects(s2.done, (e) => e.code === 'cancelled');
  const st = await c.status();
  assert.equal(st.requests.length, 0, 'nothing left in flight');
  c.close();
});

test('connection refused: bounded retry, then MdcConnectionError unreachable', { timeout: 20000 }, async () => {
  const port = await new Promise((res) => { const srv = net.createServer(); srv.listen(0, '127.0.0.1', () => { const p = srv.address().port; srv.close(() => res(p)); }); });
  const c = new MdcClient(`ws://127.0.0.1:${port}/`, { WebSocket, retries: 2, retryDelayMs: 40 });
  const retries = [];
  c.on('retry', (r) => retries.push(r.delayMs));
  const t0 = performance.now();
  await assert.rejects(c.connect(), (e) => e instanceof MdcConnectionError && e.code === 'unreachable' && /after 3 attempts/.test(e.message));
  const ms = performance.now() - t0;
  assert.deepEqual(retries, [40, 80], 'two retries with doubling delays');
  assert.ok(ms < 5000, `gave up after ${ms.toFixed(0)} ms`);
  // a request on a client that cannot connect ends with the same error
  const s = c.complete({ clip_a: walk(2), clip_b: walk(2), gap: 1 });
  await assert.rejects(s.done, (e) => e.code === 'unreachable');
});

test('no WebSocket constructor in Node: a clear error naming the option', () => {
  assert.throws(() => new MdcClient('ws://127.0.0.1:1/', { WebSocket: null }), (e) => e.code === 'bad_request' && /opts\.WebSocket/.test(e.message));
});

test('a dropped connection ends the requests in flight; the next request reconnects', opt, async () => {
  const c = client();
  const hello = await c.connect();
  const s = c.complete(request(hello, { steps: hello.limits.max_steps, gap: 200 }));
  await new Promise((r) => s.on('accepted', r));
  const closed = new Promise((r) => c.on('close', r));
  c.ws.terminate(); // the `ws` package: drop the TCP connection without a close frame
  await assert.rejects(s.done, (e) => e instanceof MdcConnectionError && e.code === 'connection_closed' && /code 1006/.test(e.message));
  await closed;
  assert.equal(c.connected, false);
  const done = await c.complete(request(hello)).done;
  assert.equal(done.type, 'done', 'reconnected for the next request');
  c.close();
});

test('keepalive: an idle connection is probed with status and stays open', opt, async () => {
  const c = client({ keepaliveMs: 100, keepaliveTimeoutMs: 2000 });
  await c.connect();
  let sent = 0;
  const orig = c.ws.send.bind(c.ws);
  c.ws.send = (t) => { if (JSON.parse(t).type === 'status') sent++; orig(t); };
  await new Promise((r) => setTimeout(r, 700));
  assert.ok(sent >= 2, `${sent} keepalive probes in 700 ms`);
  assert.ok(c.connected);
  const st = await c.status(); // a user's status call is not confused with the probes
  assert.equal(st.type, 'status');
  c.close();
});
