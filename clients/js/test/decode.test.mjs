// The binary decoder against PROTOCOL.md's header example and every refusal the C decoder
// makes (mdc_proto_decode_bin): short, magic, version, kind, dims, sensor tag, length, NaN.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { decodeBinary, encodeBinary, MdcError } from '../src/index.js';

const hex = (s) => Uint8Array.from(s.replace(/\s+/g, '').match(/../g).map((b) => parseInt(b, 16)));

test('PROTOCOL.md header example decodes field by field', () => {
  const head = hex('4d444342 01012000 04030201 0605ffff 0a090807 02000000 11000300 00004842');
  const msg = new Uint8Array(32 + 2 * 51 * 4);
  msg.set(head);
  const m = decodeBinary(msg);
  assert.equal(m.type, 'frames');
  assert.equal(m.handle, 0x01020304);
  assert.equal(m.sample, 0x0506);
  assert.equal(m.first, 0x0708090a);
  assert.equal(m.count, 2);
  assert.equal(m.rate, 50);
  assert.equal(m.data.length, 102);
});

test('encode/decode round trip, frames and imu, and a Node Buffer at an odd offset', () => {
  const data = Float32Array.from({ length: 3 * 51 }, (_, i) => i * 0.25 - 7);
  const buf = encodeBinary({ type: 'frames', handle: 9, sample: 1, first: 40, count: 3, dim1: 17, dim2: 3, rate: 50, data });
  const m = decodeBinary(buf);
  assert.deepEqual([...m.data], [...data]);
  const imu = encodeBinary({ type: 'imu', handle: 9, sample: 0, sensor: 2, first: 0, count: 4, dim1: 9, dim2: 1, rate: 100, data: new Float32Array(36).fill(9.8) });
  const mi = decodeBinary(imu);
  assert.equal(mi.type, 'imu'); assert.equal(mi.sensor, 2); assert.equal(mi.dim1, 9);
  // a Buffer whose bytes start at an odd offset of its ArrayBuffer: copied, not misread
  const big = Buffer.alloc(buf.byteLength + 1);
  Buffer.from(buf).copy(big, 1);
  const odd = decodeBinary(big.subarray(1));
  assert.deepEqual([...odd.data], [...data]);
});

test('a longer header (a later minor) is skipped by its size field', () => {
  const body = Float32Array.from({ length: 51 }, (_, i) => i);
  const v1 = new Uint8Array(encodeBinary({ type: 'frames', handle: 1, sample: 0, first: 0, count: 1, dim1: 17, dim2: 3, rate: 30, data: body }));
  const v = new Uint8Array(36 + 51 * 4);
  v.set(v1.subarray(0, 32));
  new DataView(v.buffer).setUint16(6, 36, true);
  v.set(v1.subarray(32), 36);
  assert.deepEqual([...decodeBinary(v).data], [...body]);
});

test('refusals name what is wrong, with the protocol codes', () => {
  const good = new Uint8Array(encodeBinary({ type: 'frames', handle: 1, sample: 0, first: 0, count: 1, dim1: 17, dim2: 3, rate: 50, data: new Float32Array(51) }));
  const mut = (f) => { const c = good.slice(); f(new DataView(c.buffer)); return c; };
  const cases = [
    ['short', good.subarray(0, 31), 'bad_binary', /31 bytes/],
    ['magic', mut((d) => d.setUint8(0, 0x58)), 'bad_binary', /magic/],
    ['version', mut((d) => d.setUint8(4, 2)), 'unsupported_version', /version 2/],
    ['kind', mut((d) => d.setUint8(5, 7)), 'bad_binary', /kind 7/],
    ['dims', mut((d) => d.setUint16(24, 16, true)), 'bad_binary', /16 x 3/],
    ['flags', mut((d) => d.setUint16(14, 0, true)), 'bad_binary', /flags 0x0/],
    ['length', good.subarray(0, good.length - 4), 'bad_binary', /expected/],
    ['count', mut((d) => d.setUint32(20, 2 ** 31, true)), 'out_of_range', /count/],
    ['NaN', mut((d) => d.setFloat32(32 + 4 * 7, NaN, true)), 'not_finite', /value 7/],
    ['Infinity', mut((d) => d.setFloat32(32, Infinity, true)), 'not_finite', /value 0/],
  ];
  for (const [name, bytes, code, re] of cases) {
    assert.throws(() => decodeBinary(bytes), (e) => e instanceof MdcError && e.code === code && re.test(e.message), name);
  }
  assert.throws(() => decodeBinary('MDCB'), (e) => e.code === 'bad_binary');
});

test('kind 3 rig frames with contact bytes, and kind 1 with contacts (minor 3)', () => {
  const J = 22, stride = 3 + 4 * J;
  const data = Float32Array.from({ length: 2 * stride }, (_, i) => (i % stride < 3 ? i : (i % 4 === 3 ? 1 : 0)));
  const buf = encodeBinary({ type: 'rotations', handle: 3, sample: 0, first: 10, count: 2, dim1: J, dim2: 4, rate: 50, data, contacts: [3, 1] });
  assert.equal(buf.byteLength, 32 + 2 * stride * 4 + 2);
  const m = decodeBinary(buf);
  assert.equal(m.type, 'rotations');
  assert.equal(m.dim1, J);
  assert.deepEqual([...m.data], [...data]);
  assert.deepEqual([...m.contacts], [3, 1]);
  // PROTOCOL.md: a 40-frame chunk on a 22-joint rig is 14,592 bytes (14,632 with contacts)
  const forty = (c) => encodeBinary({ type: 'rotations', handle: 1, sample: 0, first: 0, count: 40, dim1: 22, dim2: 4, rate: 50, data: new Float32Array(40 * stride), contacts: c }).byteLength;
  assert.equal(forty(undefined), 14592);
  assert.equal(forty(new Uint8Array(40)), 14632);
  const pos = encodeBinary({ type: 'frames', handle: 3, sample: 0, first: 0, count: 2, dim1: 17, dim2: 3, rate: 50, data: new Float32Array(102), contacts: [0, 2] });
  assert.deepEqual([...decodeBinary(pos).contacts], [0, 2]);
  const bytes = new Uint8Array(buf.slice(0));
  bytes[bytes.length - 1] = 4;
  assert.throws(() => decodeBinary(bytes), (e) => e.code === 'bad_binary' && /contact byte 1/.test(e.message));
  const d4 = new Uint8Array(buf.slice(0));
  new DataView(d4.buffer).setUint16(26, 3, true);
  assert.throws(() => decodeBinary(d4), (e) => e.code === 'bad_binary' && /x 4/.test(e.message));
  const zero = new Uint8Array(buf.slice(0));
  new DataView(zero.buffer).setUint16(24, 0, true);
  assert.throws(() => decodeBinary(zero), (e) => e.code === 'bad_binary' && /1\.\.256/.test(e.message));
});
