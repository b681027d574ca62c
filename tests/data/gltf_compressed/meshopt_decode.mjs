// Writes a copy of an EXT_meshopt_compression file with its buffer views decoded by
// meshoptimizer's own decoder (the npm package glTF Transform reads meshopt files with) and the
// extension removed: the exact data a decoder must give, to test ours against (README.md).
//
// Run from a folder where `npm install @gltf-transform/core@4.5.1 @gltf-transform/extensions@4.5.1
// meshoptimizer` was done:
//   node meshopt_decode.mjs IN.glb OUT.glb
import { NodeIO } from '@gltf-transform/core';
import { ALL_EXTENSIONS } from '@gltf-transform/extensions';
import { MeshoptDecoder } from 'meshoptimizer';

const [input, output] = process.argv.slice(2);
await MeshoptDecoder.ready;
const io = new NodeIO().registerExtensions(ALL_EXTENSIONS).registerDependencies({ 'meshopt.decoder': MeshoptDecoder });
const doc = await io.read(input);
for (const extension of doc.getRoot().listExtensionsUsed()) {
	if (extension.extensionName === 'EXT_meshopt_compression') extension.dispose();
}
await io.write(output, doc);
