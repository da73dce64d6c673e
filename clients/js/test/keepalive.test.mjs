// Keepalive timeout, against a stand-in that answers hello and then nothing (a hung server
// or a half-open connection; a real mdcd always answers status). The client must close the
// connection and end the request in flight with code timeout, within a bounded time.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { WebSocketServer } from 'ws';
import { MdcClient, MdcConnectionError } from '../src/index.js';
import { WebSocket, walk } from './helpers.mjs';

test('no answer to the keepalive: the connection is closed and requests end with timeout', { timeout: 10000 }, async () => {
  const wss = new WebSocketServer({ host: '127.0.0.1', port: 0, handleProtocols: (p) => (p.has('mdc.v1') ? 'mdc.v1' : false) });
  await new Promise((r) => wss.on('listening', r));
  wss.on('connection', (ws) => ws.on('message', (d) => {
    const m = JSON.parse(String(d));
    if (m.type === 'hello') ws.send(JSON.stringify({ type: 'hello', server: 'stand-in', version: 1, minor: 2, rate: 50, model: { his: 1, fut: 1 }, limits: {} }));
    if (m.type === 'complete') ws.send(JSON.stringify({ type: 'accepted', id: m.id, handle: 1, position: 0, seed: 1, frames: 3, rate: 50 }));
  }));
  const c = new MdcClient(`ws://127.0.0.1:${wss.address().port}/`, { WebSocket, keepaliveMs: 100, keepaliveTimeoutMs: 300 });
  await c.connect();
  const s = c.complete({ clip_a: walk(2), clip_b: walk(2), gap: 1 });
  const t0 = performance.now();
  await assert.rejects(s.done, (e) => e instanceof MdcConnectionError && e.code === 'timeout' && /keepalive/.test(e.message));
  const ms = performance.now() - t0;
  assert.ok(ms < 3000, `detected after ${ms.toFixed(0)} ms`);
  assert.equal(c.connected, false);
  await new Promise((r) => wss.close(r));
});

test('no hello within helloTimeoutMs: timeout after the bounded retries', { timeout: 10000 }, async () => {
  const wss = new WebSocketServer({ host: '127.0.0.1', port: 0, handleProtocols: () => 'mdc.v1' });
  await new Promise((r) => wss.on('listening', r));
  const c = new MdcClient(`ws://127.0.0.1:${wss.address().port}/`, { WebSocket, helloTimeoutMs: 200, retries: 1, retryDelayMs: 20 });
  await assert.rejects(c.connect(), (e) => e.code === 'timeout' && /2 attempts/.test(e.message));
  for (const ws of wss.clients) ws.terminate();
  await new Promise((r) => wss.close(r));
});
