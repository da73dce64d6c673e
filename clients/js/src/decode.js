// decode.js - the binary frames and IMU chunks of mdc.v1 (proto/PROTOCOL.md, "Binary
// messages"): a 32-byte little-endian header, then float32 values. Checked as the C decoder
// (mdc_proto_decode_bin) checks them: magic, version, kind, the dims for the kind, the sensor
// tag, the exact length, and finite values. A header longer than 32 bytes (a later minor) is
// skipped by its size field.
//
// The values are returned as a Float32Array view into the message when the payload is
// 4-byte aligned (no copy), else as a copy.

import { MdcError } from './errors.js';

export const HEADER_BYTES = 32;
export const KIND_FRAMES = 1;
export const KIND_IMU = 2;

function bad(msg) { return new MdcError('bad_binary', `binary message: ${msg}`); }

/**
 * @param {ArrayBuffer | ArrayBufferView} msg one binary WebSocket message
 * @returns {{type: 'frames'|'imu', handle: number, sample: number, sensor: number,
 *            first: number, count: number, dim1: number, dim2: number, rate: number,
 *            data: Float32Array}}
 * @throws {MdcError} code bad_binary, unsupported_version, out_of_range or not_finite
 */
export function decodeBinary(msg) {
  let buf, off, len;
  if (msg instanceof ArrayBuffer) { buf = msg; off = 0; len = msg.byteLength; }
  else if (ArrayBuffer.isView(msg)) { buf = msg.buffer; off = msg.byteOffset; len = msg.byteLength; }
  else throw bad(`expected an ArrayBuffer or a typed array, got ${typeof msg}`);
  if (len < HEADER_BYTES) throw bad(`${len} bytes, the header alone is ${HEADER_BYTES}`);
  const v = new DataView(buf, off, len);
  if (v.getUint32(0, false) !== 0x4d444342) throw bad('bad magic (expected "MDCB")');
  const version = v.getUint8(4);
  if (version !== 1) throw new MdcError('unsupported_version', `binary message: version ${version}, this library reads 1`);
  const kind = v.getUint8(5);
  const hdr = v.getUint16(6, true);
  const m = {
    type: kind === KIND_FRAMES ? 'frames' : kind === KIND_IMU ? 'imu' : null,
    handle: v.getUint32(8, true), sample: v.getUint16(12, true), sensor: v.getUint16(14, true),
    first: v.getUint32(16, true), count: v.getUint32(20, true), dim1: v.getUint16(24, true),
    dim2: v.getUint16(26, true), rate: v.getFloat32(28, true), data: null,
  };
  if (!m.type) throw bad(`kind ${kind} (1 = frames, 2 = imu)`);
  if (hdr < HEADER_BYTES) throw bad(`header size ${hdr}, at least ${HEADER_BYTES}`);
  if (m.type === 'frames' && (m.dim1 !== 17 || m.dim2 !== 3 || m.sensor !== 0xffff))
    throw bad(`frames with dims ${m.dim1} x ${m.dim2} and sensor ${m.sensor} (expected 17 x 3, 0xffff)`);
  if (m.type === 'imu' && ((m.dim1 !== 6 && m.dim1 !== 9) || m.dim2 !== 1))
    throw bad(`imu with dims ${m.dim1} x ${m.dim2} (expected 6 or 9 x 1)`);
  if (m.count >= 2 ** 31) throw new MdcError('out_of_range', `binary message: count ${m.count} is out of range`);
  const nval = m.count * m.dim1 * m.dim2;
  if (len !== hdr + nval * 4) throw bad(`${len} bytes, expected ${hdr + nval * 4} for ${m.count} rows`);
  const start = off + hdr;
  m.data = start % 4 === 0 ? new Float32Array(buf, start, nval)
    : new Float32Array(buf.slice(start, start + nval * 4));
  const d = m.data;
  for (let i = 0; i < nval; i++) {
    // x - x is 0 for finite x, NaN for NaN and Infinity: one compare per value
    if (d[i] - d[i] !== 0) throw new MdcError('not_finite', `binary message: value ${i} is not finite`);
  }
  return m;
}

/**
 * Encodes a chunk in the same layout (tests, and servers written in JavaScript).
 * @param {{type: 'frames'|'imu', handle: number, sample: number, sensor?: number, first: number,
 *          count: number, dim1: number, dim2: number, rate: number, data: ArrayLike<number>}} m
 * @returns {ArrayBuffer}
 */
export function encodeBinary(m) {
  const nval = m.count * m.dim1 * m.dim2;
  if (m.data.length !== nval) throw new MdcError('bad_request', `encodeBinary: data has ${m.data.length} values, count x dim1 x dim2 is ${nval}`);
  const out = new ArrayBuffer(HEADER_BYTES + nval * 4);
  const v = new DataView(out);
  v.setUint32(0, 0x4d444342, false);
  v.setUint8(4, 1);
  v.setUint8(5, m.type === 'imu' ? KIND_IMU : KIND_FRAMES);
  v.setUint16(6, HEADER_BYTES, true);
  v.setUint32(8, m.handle, true);
  v.setUint16(12, m.sample, true);
  v.setUint16(14, m.type === 'imu' ? m.sensor : 0xffff, true);
  v.setUint32(16, m.first, true);
  v.setUint32(20, m.count, true);
  v.setUint16(24, m.dim1, true);
  v.setUint16(26, m.dim2, true);
  v.setFloat32(28, m.rate, true);
  new Float32Array(out, HEADER_BYTES, nval).set(m.data);
  return out;
}
