// Writes a copy of a glTF file with every accessor stored sparse (glTF 2.0, 3.6.2.3), through
// glTF Transform's own writer: `gltf-transform sparse` only chooses accessors whose elements are
// more than two thirds zero, and this makes the positions, normals, tangents, texture
// coordinates, colours and indices sparse too (README.md).
//
// Run from a folder where `npm install @gltf-transform/core@4.5.1` was done:
//   node sparse_all.mjs IN.glb OUT.glb
import { NodeIO } from '@gltf-transform/core';

const [input, output] = process.argv.slice(2);
const io = new NodeIO();
const doc = await io.read(input);
for (const accessor of doc.getRoot().listAccessors()) accessor.setSparse(true);
await io.write(output, doc);
