// proto.js - the viewer's connection, a thin adapter over the client library (clients/js,
// served here as ./mdc/): the library speaks the protocol (proto/PROTOCOL.md), decodes the
// binary chunks and routes replies; this file keeps the callback shape app.js was written
// against.
//
//   const c = new MdcClient(url);  const hello = await c.open();
//   const id = c.complete({clip_a, clip_b, gap, ...}, {onAccepted, onProgress, onFrames,
//                          onImu, onDone, onError});
//   c.cancel(id);
//
// onFrames and onImu get {sample, first, count, rate, data: Float32Array} (and channels, name
// for IMU); onError gets {code, message, path?} with the protocol's code. No retries here: the
// page shows "no server" at once and the user reloads.

import { MdcClient as Client, SUBPROTOCOL, decodeBinary } from './mdc/index.js';

export { SUBPROTOCOL, decodeBinary };

export class MdcClient {
  constructor(url) {
    this.url = url;
    this.lib = new Client(url, { retries: 0, client: 'mdc-viewer/0.2' });
    this.streams = new Map(); // id -> MdcStream in flight
    this.onClose = null;
    this.onStray = null; // errors without a request (e.g. bad_json with id null)
    this.lib.on('close', (ev) => this.onClose?.(ev));
    this.lib.on('stray', (e) => this.onStray?.({ code: e.code, message: e.message }));
  }

  get hello() { return this.lib.hello; }

  get connected() { return this.lib.connected; }

  open(timeoutMs = 5000) {
    this.lib.opts.helloTimeoutMs = timeoutMs;
    return this.lib.connect();
  }

  complete(req, h) {
    const s = this.lib.complete(req, { buffer: false });
    this.streams.set(s.id, s);
    s.on('accepted', (m) => h.onAccepted?.(m)).on('progress', (m) => h.onProgress?.(m));
    s.on('frames', (c) => h.onFrames?.(c)).on('imu', (c) => h.onImu?.(c));
    s.done.then((d) => { this.streams.delete(s.id); h.onDone?.(d); },
      (e) => { this.streams.delete(s.id); h.onError?.({ code: e.code, message: e.message, path: e.path, id: e.id }); });
    return s.id;
  }

  cancel(id) { this.streams.get(id)?.cancel(); }

  close() { this.lib.close(); }
}
