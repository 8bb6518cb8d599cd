// three_tile.mjs: loads a baked tile in the browser pages with three.js GLTFLoader + DRACOLoader
// (the wasm decoder shipped in node_modules/three) and MeshoptDecoder (meshopt tiles), as a glTF
// viewer does. The page's import map
// resolves 'three/addons/'; the test serves this file beside the page.
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { DRACOLoader } from 'three/addons/loaders/DRACOLoader.js';
import { MeshoptDecoder } from 'three/addons/libs/meshopt_decoder.module.js';

export async function loadTile(url) {
  const draco = new DRACOLoader();
  draco.setDecoderPath('/node_modules/three/examples/jsm/libs/draco/');
  draco.setDecoderConfig({ type: 'wasm' });
  const loader = new GLTFLoader();
  loader.setDRACOLoader(draco);
  loader.setMeshoptDecoder(MeshoptDecoder);
  try {
    return await loader.loadAsync(url);
  } finally {
    draco.dispose();
  }
}
