'use strict';
// node --test: the interface's framing and the stand-in's label code and noise.
const test = require('node:test');
const assert = require('node:assert');
const { HEADER_LEN, NO_PART, decodeFrameHeader, encodeMaskHeader } = require('./protocol');
const { decode, grow, ragged } = require('./standin');

function frameHeader(w, h, seq) {
  const b = Buffer.alloc(HEADER_LEN);
  b.write('SKFR', 0, 'latin1');
  b.writeUInt16LE(1, 4);
  b.writeUInt16LE(1, 6);
  b.writeBigUInt64LE(BigInt(seq), 8);
  b.writeBigUInt64LE(123456789n, 16);
  b.writeUInt32LE(w, 24);
  b.writeUInt32LE(h, 28);
  b.writeUInt32LE(w * h * 3, 32);
  return b;
}

test('a frame header decodes and the mask echoes its sequence and time', () => {
  const h = decodeFrameHeader(frameHeader(4, 3, 7));
  assert.deepStrictEqual([h.width, h.height, h.seq, h.tCaptureNs], [4, 3, 7n, 123456789n]);
  const m = encodeMaskHeader(h);
  assert.strictEqual(m.toString('latin1', 0, 4), 'SKMK');
  assert.strictEqual(m.readUInt16LE(6), 2);
  assert.strictEqual(m.readBigUInt64LE(8), 7n);
  assert.strictEqual(m.readBigUInt64LE(16), 123456789n);
  assert.strictEqual(m.readUInt32LE(32), 12);
});

test('bad frame headers are refused with the reason', () => {
  const b = frameHeader(4, 3, 1);
  b.write('XXXX', 0, 'latin1');
  assert.throws(() => decodeFrameHeader(b), /not a frame/);
  const c = frameHeader(4, 3, 1);
  c.writeUInt32LE(5, 32);
  assert.throws(() => decodeFrameHeader(c), /payload 5 bytes/);
});

test('the label code reads back, and the noise grows, shrinks and frays the torso', () => {
  const w = 5, h = 5, rgb = Buffer.alloc(w * h * 3);
  for (let y = 1; y < 4; y++) for (let x = 1; x < 4; x++) rgb.set([140, 200, 115], 3 * (y * w + x));
  const ids = decode(rgb, w * h);
  assert.strictEqual(ids.filter((i) => i === 13).length, 9);
  assert.strictEqual(ids[0], NO_PART);
  assert.strictEqual(grow(ids, w, h, 1).filter((i) => i === 13).length, 21);
  assert.strictEqual(grow(ids, w, h, -1).filter((i) => i === 13).length, 1);
  const all = ragged(ids, w, h, 1.0, () => 0);
  assert.strictEqual(all.filter((i) => i === 13).length, 1, 'p = 1 frays every boundary pixel');
});
