// decode.js - the binary frames and IMU chunks of mdc.v1 (proto/PROTOCOL.md, "Binary
// messages"): a 32-byte little-endian header, then float32 values. Checked as the C decoder
// (mdc_proto_decode_bin) checks them: magic, version, kind, the dims for the kind, the sensor
// tag, the exact length, and finite values. A header longer than 32 bytes (a later minor) is
// skipped by its size field.
//
// Kind 3 (minor 3, "Binary rig frames") carries rotation frames on a declared rig: per frame
// the root translation x, y, z then J quaternions w, x, y, z. The sensor field is a flag there
// and on kind 1: 0xfffe means one contact byte per frame follows the values (bit 0 left foot
// planted, bit 1 right), returned as `contacts`.
//
// The values are returned as a Float32Array view into the message when the payload is
// 4-byte aligned (no copy), else as a copy.

import { MdcError } from './errors.js';

export const HEADER_BYTES = 32;
export const KIND_FRAMES = 1;
export const KIND_IMU = 2;
export const KIND_RIG = 3;
export const FLAG_NONE = 0xffff;
export const FLAG_CONTACTS = 0xfffe;
const TYPES = { 1: 'frames', 2: 'imu', 3: 'rotations' };

function bad(msg) { return new MdcError('bad_binary', `binary message: ${msg}`); }

/**
 * @param {ArrayBuffer | ArrayBufferView} msg one binary WebSocket message
 * @returns {{type: 'frames'|'imu'|'rotations', handle: number, sample: number, sensor: number,
 *            first: number, count: number, dim1: number, dim2: number, rate: number,
 *            data: Float32Array, contacts: Uint8Array|null}}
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
    type: TYPES[kind] ?? null,
    handle: v.getUint32(8, true), sample: v.getUint16(12, true), sensor: v.getUint16(14, true),
    first: v.getUint32(16, true), count: v.getUint32(20, true), dim1: v.getUint16(24, true),
    dim2: v.getUint16(26, true), rate: v.getFloat32(28, true), data: null, contacts: null,
  };
  if (!m.type) throw bad(`kind ${kind} (1 = frames, 2 = imu, 3 = rig frames)`);
  if (hdr < HEADER_BYTES) throw bad(`header size ${hdr}, at least ${HEADER_BYTES}`);
  const flagged = m.type !== 'imu';
  if (flagged && m.sensor !== FLAG_NONE && m.sensor !== FLAG_CONTACTS)
    throw bad(`${m.type} with flags 0x${m.sensor.toString(16)} (expected 0xffff, or 0xfffe with contacts)`);
  if (m.type === 'frames' && (m.dim1 !== 17 || m.dim2 !== 3))
    throw bad(`frames with dims ${m.dim1} x ${m.dim2} (expected 17 x 3)`);
  if (m.type === 'rotations' && (m.dim1 < 1 || m.dim1 > 256 || m.dim2 !== 4))
    throw bad(`rig frames with dims ${m.dim1} x ${m.dim2} (expected 1..256 joints x 4)`);
  if (m.type === 'imu' && ((m.dim1 !== 6 && m.dim1 !== 9) || m.dim2 !== 1))
    throw bad(`imu with dims ${m.dim1} x ${m.dim2} (expected 6 or 9 x 1)`);
  if (m.count >= 2 ** 31) throw new MdcError('out_of_range', `binary message: count ${m.count} is out of range`);
  const nval = m.type === 'rotations' ? m.count * (3 + 4 * m.dim1) : m.count * m.dim1 * m.dim2;
  const ncontact = flagged && m.sensor === FLAG_CONTACTS ? m.count : 0;
  const want = hdr + nval * 4 + ncontact;
  if (len !== want) throw bad(`${len} bytes, expected ${want} for ${m.count} rows`);
  const start = off + hdr;
  m.data = start % 4 === 0 ? new Float32Array(buf, start, nval)
    : new Float32Array(buf.slice(start, start + nval * 4));
  const d = m.data;
  for (let i = 0; i < nval; i++) {
    // x - x is 0 for finite x, NaN for NaN and Infinity: one compare per value
    if (d[i] - d[i] !== 0) throw new MdcError('not_finite', `binary message: value ${i} is not finite`);
  }
  if (ncontact) {
    m.contacts = new Uint8Array(buf, start + nval * 4, ncontact);
    for (let i = 0; i < ncontact; i++)
      if (m.contacts[i] & ~3) throw bad(`contact byte ${i} is 0x${m.contacts[i].toString(16)} (only bits 0 and 1 are defined)`);
  }
  return m;
}

/**
 * Encodes a chunk in the same layout (tests, and servers written in JavaScript).
 * @param {{type: 'frames'|'imu'|'rotations', handle: number, sample: number, sensor?: number,
 *          first: number, count: number, dim1: number, dim2: number, rate: number,
 *          data: ArrayLike<number>, contacts?: ArrayLike<number>}} m
 * @returns {ArrayBuffer}
 */
export function encodeBinary(m) {
  const rig = m.type === 'rotations';
  const nval = rig ? m.count * (3 + 4 * m.dim1) : m.count * m.dim1 * m.dim2;
  if (m.data.length !== nval) throw new MdcError('bad_request', `encodeBinary: data has ${m.data.length} values, expected ${nval}`);
  const nc = m.contacts ? m.count : 0;
  const out = new ArrayBuffer(HEADER_BYTES + nval * 4 + nc);
  const v = new DataView(out);
  v.setUint32(0, 0x4d444342, false);
  v.setUint8(4, 1);
  v.setUint8(5, m.type === 'imu' ? KIND_IMU : rig ? KIND_RIG : KIND_FRAMES);
  v.setUint16(6, HEADER_BYTES, true);
  v.setUint32(8, m.handle, true);
  v.setUint16(12, m.sample, true);
  v.setUint16(14, m.type === 'imu' ? m.sensor : nc ? FLAG_CONTACTS : FLAG_NONE, true);
  v.setUint32(16, m.first, true);
  v.setUint32(20, m.count, true);
  v.setUint16(24, m.dim1, true);
  v.setUint16(26, m.dim2, true);
  v.setFloat32(28, m.rate, true);
  new Float32Array(out, HEADER_BYTES, nval).set(m.data);
  if (nc) new Uint8Array(out, HEADER_BYTES + nval * 4, nc).set(m.contacts);
  return out;
}
