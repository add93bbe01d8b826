'use strict';
// The segmenter interface of strokerd (README, "The segmenter interface"; the Rust side is
// daemon/src/camera/mask_protocol.rs): on one Unix stream socket the daemon sends colour
// frames and the segmenter answers each with a part-label mask. Every message is a 40-byte
// little-endian header and a payload:
//   0  magic "SKFR" (frame, daemon -> segmenter) or "SKMK" (mask, segmenter -> daemon)
//   4  u16 version = 1
//   6  u16 pixel format: 1 = RGB8 (frames), 2 = part id u8 (masks; 0..23, 255 = no body part)
//   8  u64 the frame's sequence number (a mask echoes it)
//  16  u64 the frame's capture time, CLOCK_MONOTONIC ns (a mask echoes it; the daemon matches
//      masks to depth frames by it)
//  24  u32 width   28 u32 height   32 u32 payload bytes   36 u32 reserved (0)
// The daemon serves one segmenter at a time and drops one that holds the slot without
// answering: a mask message must arrive whole within [mask] external_message_s (0.5 s) of its
// first byte, and a segmenter that answers none of the frames sent to it for external_stall_s
// (5 s) is disconnected. A segmenter connecting meanwhile waits until the slot is free; so
// connect only once the model is loaded and can answer (bodypix.js does).

const net = require('net');

const HEADER_LEN = 40;
const VERSION = 1;
const FORMAT_RGB8 = 1;
const FORMAT_PART_IDS = 2;
const NO_PART = 255;

/** Parses a frame header; throws with the reason when it is not one. */
function decodeFrameHeader(b) {
  const magic = b.toString('latin1', 0, 4);
  if (magic !== 'SKFR') throw new Error(`not a frame message (magic ${JSON.stringify(magic)})`);
  const version = b.readUInt16LE(4);
  if (version !== VERSION) throw new Error(`protocol version ${version}, this segmenter speaks 1`);
  const h = {
    format: b.readUInt16LE(6),
    seq: b.readBigUInt64LE(8),
    tCaptureNs: b.readBigUInt64LE(16),
    width: b.readUInt32LE(24),
    height: b.readUInt32LE(28),
    payloadLen: b.readUInt32LE(32),
  };
  if (h.format !== FORMAT_RGB8) throw new Error(`frame format ${h.format}, expected 1 (RGB8)`);
  if (h.payloadLen !== h.width * h.height * 3) {
    throw new Error(`frame payload ${h.payloadLen} bytes for ${h.width}x${h.height} RGB8`);
  }
  return h;
}

/** The header of the mask answering frame `h` (payload: one part id a pixel). */
function encodeMaskHeader(h) {
  const b = Buffer.alloc(HEADER_LEN);
  b.write('SKMK', 0, 'latin1');
  b.writeUInt16LE(VERSION, 4);
  b.writeUInt16LE(FORMAT_PART_IDS, 6);
  b.writeBigUInt64LE(h.seq, 8);
  b.writeBigUInt64LE(h.tCaptureNs, 16);
  b.writeUInt32LE(h.width, 24);
  b.writeUInt32LE(h.height, 28);
  b.writeUInt32LE(h.width * h.height, 32);
  return b;
}

/**
 * Connects to the daemon's socket and calls `segment(header, rgb)` for each frame; its result
 * (a Uint8Array of part ids, or a Promise of one) goes back as the frame's mask. Frames that
 * arrive while one is being segmented queue in the socket; only the newest is segmented, the
 * rest are skipped (the daemon matches masks by time, so a late mask is as good as none).
 */
function serve(socketPath, segment, { onError = (e) => console.error(e.message) } = {}) {
  return new Promise((resolve, reject) => {
    const sock = net.createConnection(socketPath);
    let buf = Buffer.alloc(0);
    let busy = false;
    let pending = null;
    const next = async () => {
      if (busy || !pending) return;
      busy = true;
      const { h, rgb } = pending;
      pending = null;
      try {
        const ids = await segment(h, rgb);
        if (ids.length !== h.width * h.height) throw new Error(`mask has ${ids.length} ids for ${h.width}x${h.height}`);
        sock.write(Buffer.concat([encodeMaskHeader(h), Buffer.from(ids.buffer, ids.byteOffset, ids.length)]));
      } catch (e) {
        onError(e);
      }
      busy = false;
      next();
    };
    sock.on('data', (chunk) => {
      buf = Buffer.concat([buf, chunk]);
      while (buf.length >= HEADER_LEN) {
        let h;
        try {
          h = decodeFrameHeader(buf.subarray(0, HEADER_LEN));
        } catch (e) {
          sock.destroy();
          reject(e);
          return;
        }
        if (buf.length < HEADER_LEN + h.payloadLen) break;
        const rgb = Buffer.from(buf.subarray(HEADER_LEN, HEADER_LEN + h.payloadLen));
        buf = buf.subarray(HEADER_LEN + h.payloadLen);
        pending = { h, rgb };
      }
      next();
    });
    sock.on('error', reject);
    sock.on('close', () => resolve());
  });
}

module.exports = { HEADER_LEN, NO_PART, FORMAT_RGB8, FORMAT_PART_IDS, decodeFrameHeader, encodeMaskHeader, serve };
