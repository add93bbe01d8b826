#!/usr/bin/env node
'use strict';
// A stand-in for BodyPix, for the tests: reads the simulator's true part labels back from its
// colour frames (the code of daemon/src/camera/sim/label_colour.rs: part k = (10k+10, 200,
// 245-10k), background black), adds label noise as a segmenter makes it, and answers through
// the same interface as bodypix.js (protocol.js).
//
//   node segmenter/standin.js SOCKET [--flip P] [--grow PX] [--seed S] [--delay-ms D]
//                                    [--stop-after N] [--connect-timeout-s T]
//   --flip P        each pixel on the torso's boundary band is flipped to background with
//                   probability P (ragged edges)
//   --grow PX       the labelled parts grow (PX > 0) or shrink (PX < 0) by PX pixels
//   --delay-ms D    answer each frame D ms late (a slow segmenter)
//   --stop-after N  answer N frames, then stay connected but answer nothing (a hung segmenter)

const { NO_PART, serve } = require('./protocol');

function args(argv) {
  const o = { socket: argv[2], flip: 0, grow: 0, seed: 1, delayMs: 0, stopAfter: Infinity, connectTimeoutS: 20 };
  for (let i = 3; i < argv.length; i += 2) {
    const v = Number(argv[i + 1]);
    if (!Number.isFinite(v)) throw new Error(`${argv[i]}: not a number: ${argv[i + 1]}`);
    const k = { '--flip': 'flip', '--grow': 'grow', '--seed': 'seed', '--delay-ms': 'delayMs', '--stop-after': 'stopAfter', '--connect-timeout-s': 'connectTimeoutS' }[argv[i]];
    if (!k) throw new Error(`unknown option ${argv[i]}`);
    o[k] = v;
  }
  if (!o.socket) throw new Error('usage: standin.js SOCKET [options]');
  return o;
}

/** Part ids from the label-coded colour. */
function decode(rgb, n) {
  const ids = new Uint8Array(n);
  for (let i = 0; i < n; i++) {
    const r = rgb[3 * i], g = rgb[3 * i + 1], b = rgb[3 * i + 2];
    const k = (r - 10) / 10;
    ids[i] = g === 200 && Number.isInteger(k) && k >= 0 && k <= 23 && b === 245 - 10 * k ? k : NO_PART;
  }
  return ids;
}

/** Grows (px > 0) or shrinks (px < 0) the labelled region by |px| 4-neighbour steps. */
function grow(ids, w, h, px) {
  let cur = ids;
  for (let s = 0; s < Math.abs(px); s++) {
    const out = Uint8Array.from(cur);
    for (let y = 0; y < h; y++) {
      for (let x = 0; x < w; x++) {
        const i = y * w + x;
        const nb = [x > 0 ? i - 1 : i, x + 1 < w ? i + 1 : i, y > 0 ? i - w : i, y + 1 < h ? i + w : i];
        if (px > 0 && cur[i] === NO_PART) {
          const j = nb.find((j) => cur[j] !== NO_PART);
          if (j !== undefined) out[i] = cur[j];
        } else if (px < 0 && cur[i] !== NO_PART && nb.some((j) => cur[j] === NO_PART)) {
          out[i] = NO_PART;
        }
      }
    }
    cur = out;
  }
  return cur;
}

/** Flips labelled pixels next to background to background with probability p (seeded). */
function ragged(ids, w, h, p, rand) {
  if (p <= 0) return ids;
  const out = Uint8Array.from(ids);
  for (let i = 0; i < ids.length; i++) {
    if (ids[i] === NO_PART) continue;
    const x = i % w, y = (i / w) | 0;
    const edge = (x > 0 && ids[i - 1] === NO_PART) || (x + 1 < w && ids[i + 1] === NO_PART) ||
      (y > 0 && ids[i - w] === NO_PART) || (y + 1 < h && ids[i + w] === NO_PART);
    if (edge && rand() < p) out[i] = NO_PART;
  }
  return out;
}

function mulberry32(a) {
  return () => {
    a |= 0; a = (a + 0x6d2b79f5) | 0;
    let t = Math.imul(a ^ (a >>> 15), 1 | a);
    t = (t + Math.imul(t ^ (t >>> 7), 61 | t)) ^ t;
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
  };
}

async function connectWithRetry(o, segment) {
  const t0 = Date.now();
  for (;;) {
    try {
      return await serve(o.socket, segment);
    } catch (e) {
      if (!['ENOENT', 'ECONNREFUSED'].includes(e.code) || Date.now() - t0 > 1000 * o.connectTimeoutS) throw e;
      await new Promise((r) => setTimeout(r, 50));
    }
  }
}

async function main() {
  const o = args(process.argv);
  const rand = mulberry32(o.seed);
  let answered = 0;
  const segment = async (h, rgb) => {
    if (answered >= o.stopAfter) return new Promise(() => {}); // hung: never answers again
    if (o.delayMs > 0) await new Promise((r) => setTimeout(r, o.delayMs));
    answered++;
    const ids = ragged(grow(decode(rgb, h.width * h.height), h.width, h.height, o.grow), h.width, h.height, o.flip, rand);
    return ids;
  };
  await connectWithRetry(o, segment);
  console.error(`standin: connection closed after ${answered} masks`);
}

if (require.main === module) {
  main().catch((e) => {
    console.error(`standin: ${e.message}`);
    process.exit(1);
  });
}

module.exports = { decode, grow, ragged };
