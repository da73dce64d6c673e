// client.js - a connection to mdcd (mdc.v1, proto/PROTOCOL.md) and the requests on it.
//
//   const c = new MdcClient('ws://127.0.0.1:8080/', { WebSocket });   // Node: the `ws` package
//   const hello = await c.connect();                                   // retried, bounded
//   const s = c.complete({ clip_a, clip_b, gap: 60, steps: 20, encoding: 'binary' });
//   s.on('progress', (p) => console.log(p.step, p.total));
//   for await (const chunk of s) if (chunk.type === 'frames') use(chunk.data);
//   const done = await s.done;   s.timing.firstFrameMs;   s.cancel();
//
// Design. One WebSocket per client. Requests are routed by id (text replies) and by the handle
// from `accepted` (binary replies). A request made while the connection is down waits for a
// (re)connection, which is tried `retries` + 1 times with doubling delays, so a dropped
// connection costs the requests in flight (they end with `connection_closed`) but not the
// client. Keepalive: when nothing has arrived for `keepaliveMs`, a `status` message is sent
// and any reply within `keepaliveTimeoutMs` proves the connection alive; else it is closed.
// (Browsers answer the server's WebSocket pings by themselves but cannot send their own.)
// Every request ends exactly once: `done` resolves, or `error` rejects with an MdcError whose
// code is the protocol's. Timing is measured here with performance.now(), from the moment the
// request is handed to the socket.

import { MdcError, MdcConnectionError } from './errors.js';
import { decodeBinary } from './decode.js';

export const SUBPROTOCOL = 'mdc.v1';
export const PROTOCOL_VERSION = 1;
export const CLIENT_MINOR = 3;
const ID_RE = /^[A-Za-z0-9_.:-]{1,64}$/;

const now = () => globalThis.performance.now();

/** The browser form of the bearer token (PROTOCOL.md, "Browser authentication", minor 3). */
export function tokenProtocol(token) {
  const bytes = new TextEncoder().encode(String(token));
  let bin = '';
  for (const b of bytes) bin += String.fromCharCode(b);
  return `base64url.bearer.mdcd.${btoa(bin).replace(/\+/g, '-').replace(/\//g, '_').replace(/=+$/, '')}`;
}
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

class Emitter {
  constructor() { this._on = new Map(); }
  /** Adds a listener; returns this. */
  on(ev, fn) {
    if (!this._on.has(ev)) this._on.set(ev, new Set());
    this._on.get(ev).add(fn);
    return this;
  }
  off(ev, fn) { this._on.get(ev)?.delete(fn); return this; }
  _emit(ev, arg) {
    for (const fn of this._on.get(ev) ?? []) {
      try { fn(arg); } catch (e) { queueMicrotask(() => { throw e; }); } // a listener's bug is its own
    }
  }
}

// ---------------------------------------------------------------------------- a request

export class MdcStream extends Emitter {
  constructor(client, type, id, buffer) {
    super();
    this.client = client;
    this.type = type;
    this.id = id;
    this.handle = null;
    this.accepted = null;
    this.result = null; // the `done` message
    this.error = null;
    this.timing = { sentAt: null, acceptedMs: null, firstFrameMs: null, firstRotationMs: null, firstPositionMs: null, doneMs: null };
    this._buffer = buffer;
    this._q = [];
    this._waiters = [];
    this._final = false;
    this._cancelled = false;
    this.done = new Promise((res, rej) => { this._resolve = res; this._reject = rej; });
    this.done.catch(() => {}); // rejection is seen by whoever awaits it; never unhandled
  }

  get finished() { return this._final; }

  /** Asks the server to stop this request; it then ends with MdcError code `cancelled`. */
  cancel() {
    if (this._final || this._cancelled) return;
    this._cancelled = true;
    if (this.timing.sentAt === null) { // not sent yet: end here
      this._end(new MdcError('cancelled', `request ${this.id} was cancelled before it was sent`, { id: this.id }));
      return;
    }
    this.client._send({ type: 'cancel', id: this.id });
  }

  /**
   * Collects the whole result: {done, rate, frames, layout, samples: one Float32Array per
   * sample (frames x values per frame), imu: one entry per sample and sensor}.
   */
  async collect() {
    const samples = [], width = [], imu = [], rot = [], rstride = [], contacts = [];
    const grow = (a, n) => { if (a.length >= n) return a; const b = new Float32Array(Math.max(n, a.length * 2)); b.set(a); return b; };
    const grow8 = (a, n) => { a ??= new Uint8Array(0); if (a.length >= n) return a; const b = new Uint8Array(Math.max(n, a.length * 2)); b.set(a); return b; };
    this.on('frames', (f) => {
      const w = (width[f.sample] = f.data.length / Math.max(1, f.count));
      samples[f.sample] = grow(samples[f.sample] ?? new Float32Array(0), (f.first + f.count) * w);
      samples[f.sample].set(f.data, f.first * w);
      if (f.contacts) {
        contacts[f.sample] = grow8(contacts[f.sample], f.first + f.count);
        contacts[f.sample].set(f.contacts, f.first);
      }
    });
    this.on('rotations', (r) => {
      rstride[r.sample] = r.stride;
      rot[r.sample] = grow(rot[r.sample] ?? new Float32Array(0), (r.first + r.count) * r.stride);
      rot[r.sample].set(r.data, r.first * r.stride);
      if (r.contacts) {
        contacts[r.sample] = grow8(contacts[r.sample], r.first + r.count);
        contacts[r.sample].set(r.contacts, r.first);
      }
    });
    this.on('imu', (c) => {
      const key = `${c.sample}/${c.sensor}`;
      let s = imu.find((x) => x.key === key);
      if (!s) imu.push((s = { key, sample: c.sample, sensor: c.sensor, name: c.name, channels: c.channels, rate: c.rate, rows: 0, data: new Float32Array(0) }));
      s.data = grow(s.data, (c.first + c.count) * c.channels);
      s.data.set(c.data, c.first * c.channels);
      s.rows = Math.max(s.rows, c.first + c.count);
    });
    const done = await this.done;
    return {
      done, rate: done.rate, frames: done.frames, layout: done.layout,
      samples: samples.map((a, i) => a.subarray(0, done.frames * width[i])),
      rotations: rot.map((a, i) => a.subarray(0, done.frames * rstride[i])),
      stride: rstride[0] ?? null,
      contacts: contacts.map((a) => a.subarray(0, done.frames)),
      imu: imu.map(({ key, ...s }) => ({ ...s, data: s.data.subarray(0, s.rows * s.channels) })),
    };
  }

  [Symbol.asyncIterator]() {
    return {
      next: () => {
        if (this._q.length) return Promise.resolve({ value: this._q.shift(), done: false });
        if (this._final) return this.error ? Promise.reject(this.error) : Promise.resolve({ value: undefined, done: true });
        return new Promise((res, rej) => this._waiters.push({ res, rej }));
      },
      // `break` out of a for-await loop: the request is cancelled if still running
      return: () => { if (!this._final) this.cancel(); this._q.length = 0; return Promise.resolve({ value: undefined, done: true }); },
      [Symbol.asyncIterator]() { return this; },
    };
  }

  _push(item) {
    if (this._waiters.length) this._waiters.shift().res({ value: item, done: false });
    else if (this._buffer) this._q.push(item);
  }

  _chunk(item) {
    if (item.type !== 'imu') {
      const t = this.timing, ms = now() - t.sentAt;
      if (t.firstFrameMs === null) t.firstFrameMs = ms;
      if (item.type === 'rotations' && t.firstRotationMs === null) t.firstRotationMs = ms;
      if (item.type === 'frames' && t.firstPositionMs === null) t.firstPositionMs = ms;
    }
    this._emit(item.type, item);
    this._push(item);
  }

  _onText(m) {
    switch (m.type) {
      case 'accepted':
        this.handle = m.handle;
        this.accepted = m;
        this.timing.acceptedMs = now() - this.timing.sentAt;
        this._emit('accepted', m);
        break;
      case 'progress': this._emit('progress', m); break;
      case 'frames': {
        const base = { handle: m.handle, sample: m.sample, first: m.first, count: m.count, rate: m.rate };
        let contacts = null;
        if (Array.isArray(m.contacts)) contacts = Uint8Array.from(m.contacts, (c) => (c[0] ? 1 : 0) | (c[1] ? 2 : 0));
        if (Array.isArray(m.rotations)) {
          // the binary kind-3 layout: per frame root x, y, z then J quaternions w, x, y, z
          const J = m.rotations[0]?.length ?? 0, stride = 3 + 4 * J;
          const data = new Float32Array(m.count * stride);
          for (let f = 0; f < m.count; f++) {
            const o = f * stride, r = m.root?.[f] ?? [0, 0, 0], q = m.rotations[f];
            data[o] = r[0]; data[o + 1] = r[1]; data[o + 2] = r[2];
            for (let j = 0; j < J; j++) data.set(q[j], o + 3 + 4 * j);
          }
          this._chunk({ type: 'rotations', ...base, joints: J, stride, data, contacts });
        }
        if (Array.isArray(m.frames)) this._chunk({ type: 'frames', ...base, data: Float32Array.from(m.frames.flat(2)), contacts });
        break;
      }
      case 'imu':
        this._chunk({ type: 'imu', handle: m.handle, sample: m.sample, sensor: m.sensor, name: m.name, first: m.first, count: m.count, channels: m.channels, rate: m.rate, data: Float32Array.from(m.data.flat()) });
        break;
      case 'done':
        this.timing.doneMs = now() - this.timing.sentAt;
        this.result = m;
        this._end(null, m);
        break;
      case 'error': this._end(MdcError.fromServer(m)); break;
      default: break; // clients ignore what they do not know (PROTOCOL.md, versioning)
    }
  }

  _onBinary(b) {
    if (b.type === 'frames') this._chunk({ type: 'frames', handle: b.handle, sample: b.sample, first: b.first, count: b.count, rate: b.rate, data: b.data, contacts: b.contacts });
    else if (b.type === 'rotations') this._chunk({ type: 'rotations', handle: b.handle, sample: b.sample, first: b.first, count: b.count, rate: b.rate, joints: b.dim1, stride: 3 + 4 * b.dim1, data: b.data, contacts: b.contacts });
    else this._chunk({ type: 'imu', handle: b.handle, sample: b.sample, sensor: b.sensor, name: this._sensorName(b.sensor), first: b.first, count: b.count, channels: b.dim1, rate: b.rate, data: b.data });
  }

  _sensorName(i) {
    const s = this._req?.imu?.[i];
    return s ? s.name ?? s.joint : String(i);
  }

  _end(err, doneMsg) {
    if (this._final) return;
    this._final = true;
    this.client._forget(this);
    if (err) {
      this.error = err;
      this._emit('error', err);
      for (const w of this._waiters.splice(0)) w.rej(err);
      this._reject(err);
    } else {
      this._emit('done', doneMsg);
      for (const w of this._waiters.splice(0)) w.res({ value: undefined, done: true });
      this._resolve(doneMsg);
    }
  }
}

// ---------------------------------------------------------------------------- the client

export class MdcClient extends Emitter {
  /**
   * @param {string} url ws:// or wss:// URL of mdcd
   * @param {object} [opts] see index.d.ts (MdcClientOptions)
   */
  constructor(url, opts = {}) {
    super();
    this.url = url;
    this.opts = {
      retries: 3, retryDelayMs: 200, maxRetryDelayMs: 3000, helloTimeoutMs: 5000,
      keepaliveMs: 20000, keepaliveTimeoutMs: 10000, client: 'mdc-js/0.1', ...opts,
    };
    const WS = 'WebSocket' in opts ? opts.WebSocket : globalThis.WebSocket;
    if (typeof WS !== 'function') {
      throw new MdcError('bad_request', 'no WebSocket: pass opts.WebSocket (in Node 20: `import WebSocket from "ws"`)');
    }
    this._WS = WS;
    this.ws = null;
    this.hello = null;
    this._connecting = null;
    this._byId = new Map();
    this._byHandle = new Map();
    this._statusWait = []; // FIFO of {id, res, rej} (keepalive entries have keepalive: true)
    this._seq = 0;
    this._lastRx = 0;
    this._timer = null;
    this._closedByUser = false;
    this._rig = null;      // {text, reply}: the declaration, sent again after a reconnect
    this._rigWait = [];    // FIFO of {res, rej} waiting for a `rig` reply
  }

  /** The server's `rig` reply for this connection's rig, or null. */
  get rig() { return this._rig?.reply ?? null; }

  get connected() { return !!this.ws && this.ws.readyState === 1 && !!this.hello; }

  /** Opens the connection (if not open) and resolves with the server's hello. */
  connect() {
    if (this.connected) return Promise.resolve(this.hello);
    if (!this._connecting) {
      this._closedByUser = false;
      this._connecting = this._connectRetry().finally(() => { this._connecting = null; });
    }
    return this._connecting;
  }

  async _connectRetry() {
    const n = Math.max(0, this.opts.retries | 0) + 1;
    let delay = this.opts.retryDelayMs, last = null;
    for (let attempt = 1; attempt <= n; attempt++) {
      try {
        return await this._connectOnce();
      } catch (e) {
        last = e;
        if (e.fatal || this._closedByUser || attempt === n) break;
        this._emit('retry', { attempt, delayMs: delay, error: e });
        await sleep(delay);
        delay = Math.min(delay * 2, this.opts.maxRetryDelayMs);
      }
    }
    throw new MdcConnectionError(last?.code === 'timeout' ? 'timeout' : 'unreachable',
      `cannot connect to ${this.url} after ${n} attempt${n > 1 ? 's' : ''}: ${last?.message ?? 'closed'}`, { cause: last });
  }

  _connectOnce() {
    return new Promise((resolve, reject) => {
      let ws, settled = false;
      const protocols = this.opts.protocols ?? [SUBPROTOCOL];
      if (this.opts.token) protocols.push(tokenProtocol(this.opts.token));
      try {
        ws = this.opts.wsOptions ? new this._WS(this.url, protocols, this.opts.wsOptions) : new this._WS(this.url, protocols);
      } catch (e) {
        const err = new MdcConnectionError('unreachable', e.message, { cause: e });
        err.fatal = true; // a malformed URL does not get better by retrying
        reject(err);
        return;
      }
      ws.binaryType = 'arraybuffer';
      const fail = (err) => {
        if (settled) return;
        settled = true;
        clearTimeout(timer);
        try { ws.close(); } catch { /* already closing */ }
        reject(err);
      };
      const timer = setTimeout(() => fail(new MdcConnectionError('timeout', `no hello within ${this.opts.helloTimeoutMs} ms`)), this.opts.helloTimeoutMs);
      let lastErr = '';
      ws.onerror = (ev) => { lastErr = ev?.message || ev?.error?.message || 'connection error'; };
      ws.onopen = () => {
        ws.send(JSON.stringify({ type: 'hello', client: this.opts.client, version: PROTOCOL_VERSION, minor: CLIENT_MINOR }));
      };
      ws.onclose = (ev) => {
        if (!settled) {
          const m = /Unexpected server response: (\d+)/.exec(lastErr);
          const err = new MdcConnectionError('unreachable', `${lastErr || 'closed'} (close code ${ev.code})`);
          if (m) { err.status = +m[1]; if (err.status === 401 || err.status === 403 || err.status === 400) err.fatal = true; }
          fail(err);
          return;
        }
        if (this.ws === ws) this._closed(ev);
      };
      ws.onmessage = (ev) => {
        this._lastRx = now();
        if (!settled) {
          let m = null;
          try { m = typeof ev.data === 'string' ? JSON.parse(ev.data) : null; } catch { /* below */ }
          if (m && m.type === 'hello') {
            settled = true;
            clearTimeout(timer);
            this.ws = ws;
            this._startKeepalive();
            // a rig belongs to a connection: declare it again on a new one before any request
            // (`connected` stays false until then, so requests wait for it)
            const again = this._rig ? this._sendRig(this._rig.text) : Promise.resolve();
            again.then(() => { this.hello = m; this._emit('open', m); resolve(m); }, (e) => {
              e.fatal = true;
              try { ws.close(1000, 'rig refused'); } catch { /* closing */ }
              reject(e);
            });
          } else if (m && m.type === 'error') {
            const err = MdcError.fromServer(m);
            err.fatal = true;
            fail(err);
          }
          return;
        }
        this._message(ev.data);
      };
    });
  }

  _startKeepalive() {
    clearInterval(this._timer);
    const ka = this.opts.keepaliveMs;
    if (!ka) return;
    this._timer = setInterval(() => {
      if (!this.ws || this.ws.readyState !== 1) return;
      const idle = now() - this._lastRx;
      if (this._probeAt && now() - this._probeAt > this.opts.keepaliveTimeoutMs && this._lastRx < this._probeAt) {
        this._closeReason = new MdcConnectionError('timeout', `no reply to the keepalive within ${this.opts.keepaliveTimeoutMs} ms`);
        this.ws.close(4000, 'keepalive timeout');
        return;
      }
      if (idle >= ka && !this._probeAt) {
        this._probeAt = now();
        this._statusWait.push({ keepalive: true });
        this._send({ type: 'status' });
      }
    }, Math.max(50, Math.min(ka, this.opts.keepaliveTimeoutMs) / 2));
    this._timer.unref?.(); // Node: a keepalive alone does not hold the process open
  }

  _closed(ev) {
    clearInterval(this._timer);
    this._timer = null;
    this._probeAt = 0;
    const ws = this.ws;
    this.ws = null;
    this.hello = null;
    const why = this._closeReason;
    this._closeReason = null;
    for (const s of [...this._byId.values()]) {
      if (s.timing.sentAt === null) continue; // waiting for a connection: it will get one
      s._end(why ?? new MdcConnectionError('connection_closed', `the connection closed (code ${ev.code}${ev.reason ? `: ${ev.reason}` : ''}) before request ${s.id} finished`, { id: s.id }));
    }
    for (const w of this._statusWait.splice(0)) w.rej?.(new MdcConnectionError('connection_closed', 'the connection closed before the status reply'));
    for (const w of this._rigWait.splice(0)) w.rej(new MdcConnectionError('connection_closed', 'the connection closed before the rig reply'));
    this._emit('close', { code: ev.code, reason: ev.reason, byUser: this._closedByUser, ws });
  }

  _send(obj) {
    if (this.ws && this.ws.readyState === 1) this.ws.send(JSON.stringify(obj));
  }

  /** Closes the connection; requests in flight end with `connection_closed`. */
  close() {
    this._closedByUser = true;
    if (this.ws) this.ws.close(1000, 'client closed');
  }

  /**
   * Declares the connection's rig (PROTOCOL.md "rig", minor 3): {joints: [...], root_joint?,
   * units?, pose?} or {bvh: 'HIERARCHY ...'}; resolves with the server's `rig` reply (the
   * mapping it made), rejects with MdcError (bad_rig, rig_conflict, too_large, not_finite,
   * bad_field, or unknown_type from a server older than minor 3). The rig is declared again
   * by itself after a reconnection.
   */
  async declareRig(rig) {
    if (!rig || typeof rig !== 'object' || (!rig.bvh && !Array.isArray(rig.joints)))
      throw new MdcError('bad_request', 'declareRig: pass {joints: [...]} or {bvh: "HIERARCHY ..."} (PROTOCOL.md, rig)');
    const hello = await this.connect();
    if ((hello.minor ?? 0) < 3)
      throw new MdcError('unsupported', `declareRig: the server speaks mdc.v1 minor ${hello.minor ?? 0}; rigs need minor 3`);
    const text = JSON.stringify({ ...rig, type: 'rig' });
    const reply = await this._sendRig(text);
    this._rig = { text, reply };
    return reply;
  }

  _sendRig(text) {
    return new Promise((res, rej) => {
      this._rigWait.push({ res: (m) => { if (this._rig && this._rig.text === text) this._rig.reply = m; res(m); }, rej });
      this.ws.send(text);
    });
  }

  /** `status` for one request id or all of this connection's requests. */
  async status(id) {
    await this.connect();
    return new Promise((res, rej) => {
      this._statusWait.push({ id: id ?? null, res, rej });
      this._send(id ? { type: 'status', id } : { type: 'status' });
    });
  }

  /** Joins the end of clip_a to the start of clip_b (PROTOCOL.md `complete`). */
  complete(req, opts) { return this._request('complete', req, opts); }

  /** Many clips into one sequence, every junction generated (PROTOCOL.md `compose`). */
  compose(req, opts) { return this._request('compose', req, opts); }

  _request(type, req, opts = {}) {
    if (!req || typeof req !== 'object' || Array.isArray(req)) throw new MdcError('bad_request', `${type}: the request must be an object shaped as PROTOCOL.md's ${type}`);
    const id = req.id ?? `js-${Date.now().toString(36)}-${++this._seq}`;
    if (!ID_RE.test(id)) throw new MdcError('bad_request', `${type}.id: '${String(id).slice(0, 40)}' is not 1..64 characters of A-Z a-z 0-9 _ . : -`);
    if (this._byId.has(id)) throw new MdcError('duplicate_id', `${type}.id: '${id}' is still in flight on this connection`, { id });
    const s = new MdcStream(this, type, id, opts.buffer !== false);
    s._req = req;
    this._byId.set(id, s);
    const text = JSON.stringify({ ...req, type, id });
    this.connect().then(() => {
      if (s.finished) return;
      s.timing.sentAt = now();
      this.ws.send(text);
    }, (e) => s._end(e));
    return s;
  }

  _forget(s) {
    if (this._byId.get(s.id) === s) this._byId.delete(s.id);
    if (s.handle !== null && this._byHandle.get(s.handle) === s) this._byHandle.delete(s.handle);
  }

  _message(data) {
    if (typeof data !== 'string') {
      let b;
      try { b = decodeBinary(data); } catch (e) { this._emit('stray', e); return; }
      const s = this._byHandle.get(b.handle);
      if (s) s._onBinary(b);
      return;
    }
    let m;
    try { m = JSON.parse(data); } catch { this._emit('stray', new MdcError('bad_reply', 'a server message that is not JSON')); return; }
    if (m.type === 'rig') {
      this._rigWait.shift()?.res(m);
      return;
    }
    if (m.type === 'status') {
      const w = this._statusWait.shift();
      if (w?.keepalive) this._probeAt = 0;
      else w?.res(m);
      return;
    }
    const s = m.id != null ? this._byId.get(m.id) : null;
    if (s) {
      if (m.type === 'accepted') this._byHandle.set(m.handle, s);
      s._onText(m);
      return;
    }
    if (m.type === 'error') {
      // a refused rig declaration (its errors carry no id), a status that named an unknown
      // id, or an error about no request of ours
      if (m.id == null && this._rigWait.length && /^rig\b/.test(m.path ?? m.message ?? '')) {
        this._rigWait.shift().rej(MdcError.fromServer(m));
        return;
      }
      if (m.id == null && this._rigWait.length && ['bad_rig', 'rig_conflict'].includes(m.code)) {
        this._rigWait.shift().rej(MdcError.fromServer(m));
        return;
      }
      const i = this._statusWait.findIndex((w) => w.id != null && w.id === m.id);
      if (i >= 0) { this._statusWait.splice(i, 1)[0].rej(MdcError.fromServer(m)); return; }
      this._emit('stray', MdcError.fromServer(m));
    }
  }
}
