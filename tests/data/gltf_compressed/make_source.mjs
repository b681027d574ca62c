// Writes source.glb into the folder given as the first argument: the uncompressed scene every
// other file of this folder is made from (README.md).
//
// Run from a folder where `npm install @gltf-transform/core@4.5.1` was done:
//   node make_source.mjs OUT_DIR
//
// The scene has what the compressed forms must carry: a UV sphere (POSITION, NORMAL, TANGENT,
// TEXCOORD_0, COLOR_0, 16-bit TRIANGLES indices) with a base colour texture, placed by two nodes
// (one at half scale); a wavy ribbon drawn as an indexed TRIANGLE_STRIP whose colours are
// mostly black (so that `gltf-transform sparse` stores them sparse); and an animated empty node
// (rotation, translation, scale: the data meshopt's QUATERNION and EXPONENTIAL filters are for).
import { Document, NodeIO } from '@gltf-transform/core';
import fs from 'node:fs';
import path from 'node:path';
import zlib from 'node:zlib';

const out = process.argv[2] || '.';

function png(width, height, rgbAt) {
	const raw = Buffer.alloc((width * 3 + 1) * height);
	for (let y = 0; y < height; y++) {
		raw[y * (width * 3 + 1)] = 0; // filter type 0 for each row
		for (let x = 0; x < width; x++) {
			const [r, g, b] = rgbAt(x, y);
			const o = y * (width * 3 + 1) + 1 + x * 3;
			raw[o] = r;
			raw[o + 1] = g;
			raw[o + 2] = b;
		}
	}
	const chunk = (type, data) => {
		const head = Buffer.alloc(8);
		head.writeUInt32BE(data.length, 0);
		head.write(type, 4, 'ascii');
		const crc = Buffer.alloc(4);
		crc.writeUInt32BE(zlib.crc32(Buffer.concat([Buffer.from(type, 'ascii'), data])), 0);
		return Buffer.concat([head, data, crc]);
	};
	const ihdr = Buffer.alloc(13);
	ihdr.writeUInt32BE(width, 0);
	ihdr.writeUInt32BE(height, 4);
	ihdr[8] = 8; // bit depth
	ihdr[9] = 2; // RGB
	return Buffer.concat([
		Buffer.from([0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a]),
		chunk('IHDR', ihdr),
		chunk('IDAT', zlib.deflateSync(raw)),
		chunk('IEND', Buffer.alloc(0)),
	]);
}

const doc = new Document();
const buffer = doc.createBuffer();

// an 8 x 8 checker of two colours with a coloured border row and column, so that a flip or a
// shift of the texture coordinates shows
const image = png(8, 8, (x, y) => {
	if (y === 0) return [230, 40, 40];
	if (x === 0) return [40, 200, 60];
	return (x + y) % 2 ? [235, 225, 200] : [40, 60, 150];
});
const texture = doc.createTexture('checker').setImage(image).setMimeType('image/png');
const material = doc
	.createMaterial('checker')
	.setBaseColorTexture(texture)
	.setMetallicFactor(0)
	.setRoughnessFactor(0.6);

// UV sphere: rings i = 0..LAT (v = i / LAT, pole to pole), segments j = 0..LON (u = j / LON,
// the seam column doubled)
const LAT = 6, LON = 10, R = 0.6;
const pos = [], nrm = [], tan = [], uv = [], col = [], idx = [];
for (let i = 0; i <= LAT; i++) {
	const theta = (Math.PI * i) / LAT;
	for (let j = 0; j <= LON; j++) {
		const phi = (2 * Math.PI * j) / LON;
		const n = [Math.sin(theta) * Math.cos(phi), Math.cos(theta), -Math.sin(theta) * Math.sin(phi)];
		pos.push(R * n[0], R * n[1], R * n[2]);
		nrm.push(...n);
		tan.push(-Math.sin(phi), 0, -Math.cos(phi), 1); // along +u
		uv.push(j / LON, i / LAT);
		col.push(0.8 + 0.2 * n[0], 0.8 + 0.2 * n[1], 0.8 + 0.2 * n[2], 1);
	}
}
for (let i = 0; i < LAT; i++) {
	for (let j = 0; j < LON; j++) {
		const a = i * (LON + 1) + j, b = a + LON + 1;
		if (i > 0) idx.push(a, b, a + 1); // (the poles' rings would give triangles of no area)
		if (i < LAT - 1) idx.push(a + 1, b, b + 1);
	}
}
const accessor = (name, type, array) => doc.createAccessor(name).setType(type).setArray(array).setBuffer(buffer);
const sphere = doc
	.createPrimitive()
	.setAttribute('POSITION', accessor('sphere_position', 'VEC3', new Float32Array(pos)))
	.setAttribute('NORMAL', accessor('sphere_normal', 'VEC3', new Float32Array(nrm)))
	.setAttribute('TANGENT', accessor('sphere_tangent', 'VEC4', new Float32Array(tan)))
	.setAttribute('TEXCOORD_0', accessor('sphere_uv', 'VEC2', new Float32Array(uv)))
	.setAttribute('COLOR_0', accessor('sphere_color', 'VEC4', new Float32Array(col)))
	.setIndices(accessor('sphere_indices', 'SCALAR', new Uint16Array(idx)))
	.setMaterial(material);
const sphereMesh = doc.createMesh('sphere').addPrimitive(sphere);

// ribbon: 2 x 8 vertices, an indexed triangle strip; black but for four vertices
const rpos = [], rnrm = [], rcol = [], ridx = [];
for (let k = 0; k < 8; k++) {
	const x = -1 + (2 * k) / 7, z = 0.25 * Math.sin(2.2 * x);
	const slope = 0.25 * 2.2 * Math.cos(2.2 * x), len = Math.hypot(slope, 1);
	for (const y of [-0.15, 0.15]) {
		rpos.push(x, y, z);
		rnrm.push(-slope / len, 0, 1 / len);
		const lit = k === 2 || k === 5;
		rcol.push(lit ? 0.9 : 0, lit ? 0.5 : 0, lit ? (y > 0 ? 0.8 : 0.1) : 0);
		ridx.push(ridx.length);
	}
}
const ribbon = doc
	.createPrimitive()
	.setMode(5) // TRIANGLE_STRIP
	.setAttribute('POSITION', accessor('ribbon_position', 'VEC3', new Float32Array(rpos)))
	.setAttribute('NORMAL', accessor('ribbon_normal', 'VEC3', new Float32Array(rnrm)))
	.setAttribute('COLOR_0', accessor('ribbon_color', 'VEC3', new Float32Array(rcol)))
	.setIndices(accessor('ribbon_indices', 'SCALAR', new Uint16Array(ridx)));
const ribbonMesh = doc.createMesh('ribbon').addPrimitive(ribbon);

const s = Math.sin(0.25), c = Math.cos(0.25); // a rotation of 0.5 rad about (1, 2, 0) / sqrt(5)
const bigSphere = doc
	.createNode('sphere')
	.setMesh(sphereMesh)
	.setTranslation([0.25, 0.1, 0])
	.setRotation([s / Math.sqrt(5), (2 * s) / Math.sqrt(5), 0, c]);
const smallSphere = doc.createNode('small_sphere').setMesh(sphereMesh).setTranslation([-0.75, 0.45, 0.3]).setScale([0.5, 0.5, 0.5]);
const ribbonNode = doc.createNode('ribbon').setMesh(ribbonMesh).setTranslation([0, -0.6, 0.2]).setRotation([-0.2, 0, 0, Math.sqrt(1 - 0.04)]);
const spinner = doc.createNode('spinner');
doc.createScene('scene').addChild(bigSphere).addChild(smallSphere).addChild(ribbonNode).addChild(spinner);

const times = accessor('anim_time', 'SCALAR', new Float32Array([0, 0.5, 1, 1.5]));
const quats = [];
for (const t of [0, 0.5, 1, 1.5]) {
	const h = 0.6 * t, n = Math.hypot(1, 0.5, -0.3);
	quats.push((Math.sin(h) * 1) / n, (Math.sin(h) * 0.5) / n, (Math.sin(h) * -0.3) / n, Math.cos(h));
}
const rotation = accessor('anim_rotation', 'VEC4', new Float32Array(quats));
const translation = accessor('anim_translation', 'VEC3', new Float32Array([0, 0, 0, 0.5, 1.25, -2, 1.5, -0.75, 3.5, -2.25, 0.125, 1]));
const scale = accessor('anim_scale', 'VEC3', new Float32Array([1, 1, 1, 1.5, 0.75, 2, 0.5, 1.25, 3, 2, 2, 0.25]));
const animation = doc.createAnimation('spin');
for (const [target, values] of [['rotation', rotation], ['translation', translation], ['scale', scale]]) {
	const sampler = doc.createAnimationSampler().setInput(times).setOutput(values).setInterpolation('LINEAR');
	animation.addSampler(sampler).addChannel(doc.createAnimationChannel().setTargetNode(spinner).setTargetPath(target).setSampler(sampler));
}

fs.mkdirSync(out, { recursive: true });
await new NodeIO().write(path.join(out, 'source.glb'), doc);
