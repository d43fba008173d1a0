// The 3D preview of an avatar before going live: orbit controls, regular or caricature at a chosen
// exaggeration, expression presets. Any GLB loads: every mesh is shown; a mesh of the caricature
// GLB whose vertex count matches the regular GLB's mesh at the same place blends between the two
// (regular + s × (caricature − regular), the live slider's meaning), morph targets by name. The
// morphing is done on the CPU (a few thousand vertices), so changing strength never re-uploads
// three.js's morph textures.
import * as THREE from "three";
import { GLTFLoader } from "three/examples/jsm/loaders/GLTFLoader.js";
import { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";
import { presetWeights, type PresetName } from "./presets";

interface Blend {
  mesh: THREE.Mesh;
  names: string[];
  regular: Float32Array;
  caricature: Float32Array;
  /** per target: its position deltas on the regular and the caricature rig */
  deltas: { regular: Float32Array; caricature: Float32Array }[];
}

function meshes(root: THREE.Object3D): THREE.Mesh[] {
  const out: THREE.Mesh[] = [];
  root.traverse((o) => { if ((o as THREE.Mesh).isMesh) out.push(o as THREE.Mesh); });
  return out;
}

function targetNames(mesh: THREE.Mesh): string[] {
  const dict = mesh.morphTargetDictionary ?? {};
  return Object.entries(dict).sort((a, b) => a[1] - b[1]).map(([n]) => n);
}

function positions(mesh: THREE.Mesh): Float32Array {
  return Float32Array.from(mesh.geometry.getAttribute("position").array as ArrayLike<number>);
}

function deltasOf(mesh: THREE.Mesh, name: string, count: number): Float32Array {
  const i = mesh.morphTargetDictionary?.[name];
  const attr = i === undefined ? undefined : mesh.geometry.morphAttributes.position?.[i];
  if (!attr) return new Float32Array(count);
  const a = Float32Array.from(attr.array as ArrayLike<number>);
  if (mesh.geometry.morphTargetsRelative) return a;
  const base = mesh.geometry.getAttribute("position").array as ArrayLike<number>;
  for (let k = 0; k < a.length; k++) a[k] -= base[k];
  return a;
}

export class Preview {
  private renderer: THREE.WebGLRenderer;
  private scene = new THREE.Scene();
  private camera = new THREE.PerspectiveCamera(30, 1, 0.01, 10);
  private controls: OrbitControls;
  private root = new THREE.Group();
  private blends: Blend[] = [];
  private strength = 1;
  private preset: PresetName = "neutral";
  hasCaricature = false;
  renders = 0;

  constructor(private canvas: HTMLCanvasElement) {
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: false, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(Math.min(1, window.devicePixelRatio));
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.addEventListener("change", () => this.render());
    this.scene.background = new THREE.Color(0x1b1f24);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x404040, 2.0));
    const key = new THREE.DirectionalLight(0xffffff, 1.5);
    key.position.set(0.3, 0.4, 1);
    this.scene.add(key, this.root);
    canvas.addEventListener("keydown", (ev) => this.onKey(ev));
    new ResizeObserver(() => this.resize()).observe(canvas);
    this.resize();
  }

  /** The keyboard's orbit: arrows turn the head 15° a press, + and − zoom. */
  private onKey(ev: KeyboardEvent) {
    const turn = { ArrowLeft: [0, -1], ArrowRight: [0, 1], ArrowUp: [-1, 0], ArrowDown: [1, 0] }[ev.key];
    if (turn) {
      this.root.rotation.x = THREE.MathUtils.clamp(this.root.rotation.x + turn[0] * Math.PI / 12, -1.2, 1.2);
      this.root.rotation.y += turn[1] * Math.PI / 12;
    } else if (ev.key === "+" || ev.key === "=" || ev.key === "-" || ev.key === "−") {
      this.camera.position.multiplyScalar(ev.key === "-" || ev.key === "−" ? 1.15 : 1 / 1.15);
    } else {
      return;
    }
    ev.preventDefault();
    this.render();
  }

  private resize() {
    const w = this.canvas.clientWidth || 320, h = this.canvas.clientHeight || 320;
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.render();
  }

  private render() {
    requestAnimationFrame(() => {
      this.renderer.render(this.scene, this.camera);
      this.renders++;
    });
  }

  /** Loads the avatar: `caricature` may be null (no translation weights for its face model). */
  async load(regularUrl: string, caricatureUrl: string | null, headers: Record<string, string>) {
    const loader = new GLTFLoader();
    loader.setRequestHeader(headers);
    const regular = await loader.loadAsync(regularUrl);
    const caricature = caricatureUrl ? await loader.loadAsync(caricatureUrl).catch(() => null) : null;
    this.hasCaricature = caricature !== null;
    const shown = (caricature ?? regular).scene;
    const regularMeshes = meshes(regular.scene);
    this.blends = meshes(shown).map((mesh, i) => this.blendFor(mesh, regularMeshes[i] ?? mesh));
    this.root.clear();
    this.root.rotation.set(0, 0, 0);
    this.root.add(shown);
    const box = new THREE.Box3().setFromObject(shown);
    const centre = box.getCenter(new THREE.Vector3()), size = box.getSize(new THREE.Vector3()).length();
    shown.position.sub(centre);
    this.camera.position.set(0, 0, size * 2.2);
    this.controls.target.set(0, 0, 0);
    this.controls.update();
    this.apply();
  }

  private blendFor(mesh: THREE.Mesh, regularMesh: THREE.Mesh): Blend {
    const names = targetNames(mesh);
    const caricature = positions(mesh);
    const sameShape = regularMesh.geometry.getAttribute("position").count === mesh.geometry.getAttribute("position").count;
    const other = sameShape ? regularMesh : mesh;
    const blend: Blend = {
      mesh, names, caricature, regular: positions(other),
      deltas: names.map((n) => ({ caricature: deltasOf(mesh, n, caricature.length), regular: deltasOf(other, n, caricature.length) })),
    };
    // CPU morphing from here on: three's GPU morph targets would add the deltas a second time.
    mesh.geometry.morphAttributes = {};
    (mesh as { morphTargetInfluences?: number[] }).morphTargetInfluences = undefined;
    (mesh.geometry.getAttribute("position") as THREE.BufferAttribute).setUsage(THREE.DynamicDrawUsage);
    return blend;
  }

  /** 0 = the regular face; 1 = the caricature as trained; up to 2. */
  setStrength(s: number) {
    this.strength = s;
    this.apply();
  }

  setPreset(preset: PresetName) {
    this.preset = preset;
    this.apply();
  }

  private apply() {
    const s = this.hasCaricature ? this.strength : 0;
    for (const b of this.blends) {
      const attr = b.mesh.geometry.getAttribute("position") as THREE.BufferAttribute;
      const out = attr.array as Float32Array;
      const weights = presetWeights(this.preset, b.names);
      for (let k = 0; k < out.length; k++) out[k] = b.regular[k] + s * (b.caricature[k] - b.regular[k]);
      weights.forEach((w, j) => {
        if (!w) return;
        const { regular, caricature } = b.deltas[j];
        for (let k = 0; k < out.length; k++) out[k] += w * (regular[k] + s * (caricature[k] - regular[k]));
      });
      attr.needsUpdate = true;
      b.mesh.geometry.computeVertexNormals();
    }
    this.render();
  }
}
