#!/usr/bin/env node
'use strict';
// BodyPix for strokerd: segments each colour frame the daemon sends into the 24 BodyPix body
// parts and answers with the part-label mask, through the interface of protocol.js (the daemon
// keeps part 13, torso_back, by default: [mask] labels).
//
//   node segmenter/bodypix.js SOCKET MODEL_DIR [--internal-resolution R] [--threshold T]
//
// MODEL_DIR is a local copy of a BodyPix 2 model (model.json and its weight shards, e.g.
// MobileNetV1 0.75, output stride 16, 2-byte quantization): the weights are not downloaded at
// run time (the robot's network may not reach the internet). Needs `npm install` in this
// directory (package.json: @tensorflow-models/body-pix, @tensorflow/tfjs-node).

const path = require('path');
const fs = require('fs');
const { NO_PART, serve } = require('./protocol');

function parseArgs(argv) {
  const [socket, modelDir] = [argv[2], argv[3]];
  if (!socket || !modelDir) throw new Error('usage: bodypix.js SOCKET MODEL_DIR [--internal-resolution R] [--threshold T]');
  const o = { socket, modelDir, internalResolution: 'medium', threshold: 0.7, architecture: 'MobileNetV1', outputStride: 16, multiplier: 0.75, quantBytes: 2 };
  for (let i = 4; i < argv.length; i += 2) {
    if (argv[i] === '--internal-resolution') o.internalResolution = argv[i + 1];
    else if (argv[i] === '--threshold') o.threshold = Number(argv[i + 1]);
    else throw new Error(`unknown option ${argv[i]}`);
  }
  const manifest = path.join(o.modelDir, 'model.json');
  if (!fs.existsSync(manifest)) throw new Error(`${manifest}: no BodyPix model there (model.json and weight shards)`);
  return o;
}

async function main() {
  const o = parseArgs(process.argv);
  const tf = require('@tensorflow/tfjs-node');
  const bodyPix = require('@tensorflow-models/body-pix');
  const net = await bodyPix.load({
    architecture: o.architecture,
    outputStride: o.outputStride,
    multiplier: o.multiplier,
    quantBytes: o.quantBytes,
    modelUrl: 'file://' + path.resolve(o.modelDir, 'model.json'),
  });
  console.error(`bodypix: model loaded from ${o.modelDir}; serving ${o.socket}`);
  await serve(o.socket, async (h, rgb) => {
    const img = tf.tensor3d(new Uint8Array(rgb.buffer, rgb.byteOffset, rgb.length), [h.height, h.width, 3], 'int32');
    try {
      const seg = await net.segmentPersonParts(img, { internalResolution: o.internalResolution, segmentationThreshold: o.threshold });
      const ids = new Uint8Array(seg.data.length);
      for (let i = 0; i < seg.data.length; i++) ids[i] = seg.data[i] < 0 ? NO_PART : seg.data[i];
      return ids;
    } finally {
      img.dispose();
    }
  });
}

main().catch((e) => {
  console.error(`bodypix: ${e.message}`);
  process.exit(1);
});
