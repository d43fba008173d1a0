// The 3D view: loads the avatar's GLB, then per frame applies pose and vertices (or morph weights).
import * as THREE from "three";
import { GLTFLoader } from "three/examples/jsm/loaders/GLTFLoader.js";
import { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";
import { PresentQueue, RateMeter } from "./metrics";
import { applyFollow, followMap, gazeInfluences, restFace, type FollowExtras, type FollowMap } from "./follow";
import { liveIndex, VertexNormals, vertexLight, type LiveIndex, type VertexLights } from "./livemesh";

/** The share of the live view's height (or width) the avatar fills. */
const FRAME_FILL = 0.8;

const CM_TO_M = 0.01;
/** Where the browser rasterizes WebGL on the CPU (no GPU), the cost of a frame grows with its
 * pixels (drawing, then copying the canvas to the screen): the 3D view is drawn at most this many
 * pixels (400 × 300) and scaled up. Measured in headless Chromium on 2 cores, browser CPU per
 * result: 33–36 ms at 596 × 447, 30 ms at 400 × 300, 23 ms at 298 × 224. */
const SOFTWARE_MAX_PIXELS = 400 * 300;

/** Where WebGL runs in software, the live head is lit per vertex (vertexLight: the same Lambert
 * light as the GLB's metal-free, rough material gets from the scene, in the vertices' colours) and
 * drawn unlit with its texture. bench.live_view, SwiftShader's CPU per frame at load 12–17, four
 * alternating runs each: 13.2–16.6 ms (median 13.5) against 13.7–17.3 ms (15.4) for per-pixel
 * Lambert; the PBR material: 17–21 ms. */
function vertexLitOf(mesh: THREE.Mesh): THREE.Material {
  const m = (Array.isArray(mesh.material) ? mesh.material[0] : mesh.material) as THREE.MeshStandardMaterial;
  const n = mesh.geometry.getAttribute("position").count;
  const colour = new THREE.BufferAttribute(new Float32Array(n * 3).fill(1), 3);
  colour.setUsage(THREE.DynamicDrawUsage);
  mesh.geometry.setAttribute("color", colour);
  const basic = new THREE.MeshBasicMaterial({ map: m.map ?? null, color: m.color ?? 0xffffff, side: m.side,
    vertexColors: true, transparent: m.transparent, opacity: m.opacity, alphaTest: m.alphaTest });
  m.dispose();
  return basic;
}

/** A face-only GLB's material in software WebGL: Lambert, per pixel (the face moves every vertex
 * itself; three.js computes its normals). */
function lambertOf(material: THREE.Material | THREE.Material[]): THREE.Material {
  const m = (Array.isArray(material) ? material[0] : material) as THREE.MeshStandardMaterial;
  if (!m.isMeshStandardMaterial) return m;
  const lambert = new THREE.MeshLambertMaterial({ map: m.map, color: m.color, side: m.side,
    transparent: m.transparent, opacity: m.opacity, alphaTest: m.alphaTest });
  m.dispose();
  return lambert;
}

export class Viewer {
  private renderer: THREE.WebGLRenderer;
  private scene = new THREE.Scene();
  private camera: THREE.PerspectiveCamera;
  private controls: OrbitControls;
  private head = new THREE.Group();
  private mesh: THREE.Mesh | null = null;
  /** For each GLB vertex, the model vertex it copies (UV seams split vertices in the GLB). */
  private sourceVertex: Int32Array | null = null;
  /** A whole-head avatar's parts (head, eyes, teeth, tongue): each follows the face's vertices,
   * drawn through its simplified live index (livemesh.ts). */
  private parts: { mesh: THREE.Mesh; rest: Float32Array; map: FollowMap; targets: string[]; live: LiveIndex;
    normals: VertexNormals }[] = [];
  private faceRest: Float32Array | null = null;
  private names: string[] = [];
  renders = 0;
  /** Show head turns as in a mirror (like the mirrored webcam picture). */
  mirror = true;
  /** Frames drawn per second: what the HUD shows as fps. */
  readonly drawn = new RateMeter();
  private renderPending = false;
  private pending = new PresentQueue<{ vertices: Float32Array | null; rotation: number[] | null;
    weights: number[] | null }>(2);

  /** Software WebGL and a whole head: its parts are lit per vertex (vertexLitOf). */
  private vertexLit = false;
  private lights: VertexLights;
  private turn = new THREE.Matrix4();
  private turn3 = new THREE.Matrix3();

  /** The WebGL renderer's name (e.g. "SwiftShader", "llvmpipe" when there is no GPU). */
  readonly glRenderer: string;
  private software: boolean;

  constructor(private canvas: HTMLCanvasElement) {
    // No MSAA and pixel ratio 1: on a CPU-only machine the browser rasterizes in software, and
    // every millisecond spent drawing is one not spent encoding the next webcam frame.
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: false, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(1);
    const gl = this.renderer.getContext();
    const info = gl.getExtension("WEBGL_debug_renderer_info");
    this.glRenderer = String(gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER));
    this.software = /swiftshader|llvmpipe|softpipe|software/i.test(this.glRenderer);
    this.camera = new THREE.PerspectiveCamera(30, 4 / 3, 0.01, 10);
    this.camera.position.set(0, 0, 0.6);
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.addEventListener("change", () => this.requestRender());
    this.scene.background = new THREE.Color(0x202428);
    const sky = new THREE.HemisphereLight(0xffffff, 0x404040, 2.0);
    const key = new THREE.DirectionalLight(0xffffff, 1.5);
    key.position.set(0.3, 0.4, 1);
    this.scene.add(sky, key, this.head);
    const rgb = (c: THREE.Color, k: number): [number, number, number] => [c.r * k, c.g * k, c.b * k];
    const unit = (v: THREE.Vector3): [number, number, number] => v.clone().normalize().toArray();
    this.lights = { sky: rgb(sky.color, sky.intensity), ground: rgb(sky.groundColor, sky.intensity),
      up: unit(sky.position), direct: rgb(key.color, key.intensity),
      direction: unit(key.position.clone().sub(key.target.position)) };
    new ResizeObserver(() => this.resize()).observe(canvas);
    this.resize();
  }

  /** Renders on the next animation frame, once however often it is asked: the CPU the page does
   * not spend redrawing an unchanged scene goes to encoding webcam frames. Each animation frame
   * shows the next waiting result; while more wait, the next frame is asked for too. */
  requestRender() {
    if (this.renderPending) return;
    this.renderPending = true;
    requestAnimationFrame(() => {
      this.renderPending = false;
      const next = this.pending.take();
      if (next) this.apply(next.vertices, next.rotation, next.weights);
      this.render();
      if (this.pending.size) this.requestRender();
    });
  }

  private resize() {
    const w = this.canvas.clientWidth || 320, h = this.canvas.clientHeight || 240;
    this.renderer.setPixelRatio(this.software ? Math.min(1, Math.sqrt(SOFTWARE_MAX_PIXELS / (w * h))) : 1);
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.requestRender();
  }

  private render() {
    this.renderer.render(this.scene, this.camera);
    this.renders++;
    this.drawn.tick(performance.now());
  }

  /** Loads any GLB: every mesh is shown and turns with the head; the face mesh (the one carrying
   * the model's vertex map, else the one with the most morph targets, else the first) follows
   * the live vertices. */
  async load(url: string, headers: Record<string, string>) {
    const loader = new GLTFLoader();
    loader.setRequestHeader(headers);
    const gltf = await loader.loadAsync(url);
    this.head.clear();
    const meshes: THREE.Mesh[] = [];
    gltf.scene.traverse((o) => {
      if ((o as THREE.Mesh).isMesh) meshes.push(o as THREE.Mesh);
    });
    if (!meshes.length) throw new Error("The avatar file has no mesh.");
    const mesh = meshes[0];
    mesh.removeFromParent();
    mesh.position.set(0, 0, 0);
    mesh.geometry.morphAttributes = {};
    (mesh as unknown as { morphTargetInfluences?: number[] }).morphTargetInfluences = undefined;
    const extras = (mesh.userData ?? {}) as FollowExtras;
    this.sourceVertex = extras.sourceVertex ? Int32Array.from(extras.sourceVertex) : null;
    await this.setupParts(meshes);
    this.vertexLit = this.software && this.parts.length > 0;
    if (this.software) {
      for (const m of meshes) m.material = this.vertexLit ? vertexLitOf(m) : lambertOf(m.material);
    }
    const pos = mesh.geometry.getAttribute("position") as THREE.BufferAttribute;
    pos.setUsage(THREE.DynamicDrawUsage);
    this.head.clear();
    this.mesh = mesh;
    this.head.add(mesh);  // a whole head's other parts are its children
    this.frameHead();
    this.controls.update();
    if (this.vertexLit) this.lightParts();
    this.requestRender();
  }

  /** Aims the camera at the centre of everything loaded, near enough that it fills FRAME_FILL of
   * the view's height or width, whichever it reaches first (a whole head with its neck, or a face). */
  private frameHead() {
    const box = new THREE.Box3().setFromObject(this.head);
    const centre = box.getCenter(new THREE.Vector3()), extent = box.getSize(new THREE.Vector3());
    const tanHalf = Math.tan(THREE.MathUtils.degToRad(this.camera.fov / 2));
    const distance = Math.max(extent.y / tanHalf, extent.x / (tanHalf * this.camera.aspect)) / (2 * FRAME_FILL);
    this.camera.position.set(centre.x, centre.y, box.max.z + distance);
    this.controls.target.copy(centre);
  }

  /** Follow maps and live indices of a whole-head GLB's meshes; the eyes keep only their gaze
   * morph targets (the follow map moves every part with the face). */
  private async setupParts(meshes: THREE.Mesh[]) {
    this.parts = [];
    this.faceRest = null;
    for (const m of meshes) {
      const extras = (m.userData ?? {}) as FollowExtras;
      const map = followMap(extras);
      const g = m.geometry;
      if (!map || !extras.sourceVertex || !g.index) continue;
      const pos = g.getAttribute("position") as THREE.BufferAttribute;
      pos.setUsage(THREE.DynamicDrawUsage);
      (g.getAttribute("normal") as THREE.BufferAttribute | undefined)?.setUsage(THREE.DynamicDrawUsage);
      const rest = Float32Array.from(pos.array as Float32Array);
      const targets = this.keepGazeTargets(m, extras.targetNames ?? []);
      const source = Int32Array.from(extras.sourceVertex);
      let locked: Uint8Array | null = null;
      if (!this.faceRest) {  // the head: its first nFace model vertices are the face's
        this.faceRest = restFace(rest, source, map.nFace);
        // The face's own vertices stay: their detail is the expression.
        locked = Uint8Array.from(source, (s) => (s < map.nFace ? 1 : 0));
      }
      const live = await liveIndex(Uint32Array.from(g.index.array), rest, locked);
      g.setIndex(Array.from(live.index));
      this.parts.push({ mesh: m, rest, map, targets, live, normals: new VertexNormals(source) });
    }
    if (!this.faceRest) this.parts = [];
  }

  /** Drops a part's morph targets other than eyeLook* (the head's were dropped on load): the
   * names of those kept. */
  private keepGazeTargets(m: THREE.Mesh, names: string[]): string[] {
    const morph = m.geometry.morphAttributes as Record<string, (THREE.BufferAttribute | THREE.InterleavedBufferAttribute)[]>;
    const keep = Object.keys(morph).length ? names.flatMap((t, i) => (t.startsWith("eyeLook") ? [i] : [])) : [];
    const mesh = m as unknown as { morphTargetInfluences?: number[]; morphTargetDictionary?: Record<string, number> };
    mesh.morphTargetInfluences = undefined;
    mesh.morphTargetDictionary = undefined;
    if (keep.length) {
      for (const key of Object.keys(morph)) morph[key] = keep.map((i) => morph[key][i]);
      m.updateMorphTargets();
    } else {
      m.geometry.morphAttributes = {};
    }
    return keep.map((i) => names[i]);
  }

  /** The live session's blendshape names (the order of each result's weights). */
  setNames(names: string[]) {
    this.names = names;
  }

  /** Shows a result on a coming animation frame (one result per frame, in arrival order).
   * vertices: model-frame cm (n*3). rotation: row-major model->camera (OpenCV), used for head turn. */
  update(vertices: Float32Array | null, rotation: number[] | null, weights: number[] | null = null) {
    if (!this.mesh) return;
    this.pending.push({ vertices, rotation, weights });
    this.requestRender();
  }

  private apply(vertices: Float32Array | null, rotation: number[] | null, weights: number[] | null = null) {
    if (!this.mesh) return;
    if (vertices && this.parts.length && this.faceRest) {
      for (const p of this.parts) {
        const g = p.mesh.geometry;
        const pos = g.getAttribute("position") as THREE.BufferAttribute;
        const normal = g.getAttribute("normal") as THREE.BufferAttribute;
        applyFollow(pos.array as Float32Array, p.rest, p.map, vertices, this.faceRest, CM_TO_M, p.live.used);
        p.normals.compute(pos.array, p.live.index, p.live.used, normal.array as Float32Array);
        pos.needsUpdate = true;
        normal.needsUpdate = true;
        const influences = (p.mesh as unknown as { morphTargetInfluences?: number[] }).morphTargetInfluences;
        if (influences && weights) gazeInfluences(p.targets, this.names, weights).forEach((w, i) => { influences[i] = w; });
      }
    } else if (vertices) {
      const pos = this.mesh.geometry.getAttribute("position") as THREE.BufferAttribute;
      const arr = pos.array as Float32Array;
      const count = pos.count;
      const map = this.sourceVertex;
      for (let i = 0; i < count; i++) {
        const s = map ? map[i] : i;
        if (s * 3 + 2 >= vertices.length) continue;
        arr[i * 3] = vertices[s * 3] * CM_TO_M;
        arr[i * 3 + 1] = vertices[s * 3 + 1] * CM_TO_M;
        arr[i * 3 + 2] = vertices[s * 3 + 2] * CM_TO_M;
      }
      pos.needsUpdate = true;
      this.mesh.geometry.computeVertexNormals();
    }
    if (rotation && rotation.length === 9) {
      // Camera frame is OpenCV (y down, z forward); three.js looks down -z with y up: flip y and z.
      const m = new THREE.Matrix4().set(
        rotation[0], rotation[1], rotation[2], 0,
        -rotation[3], -rotation[4], -rotation[5], 0,
        -rotation[6], -rotation[7], -rotation[8], 0,
        0, 0, 0, 1,
      );
      // Mirrored (the default), the avatar moves like the mirrored webcam picture.
      if (this.mirror) {
        const flip = new THREE.Matrix4().makeScale(-1, 1, 1);
        m.premultiply(flip).multiply(flip);
      }
      this.head.quaternion.setFromRotationMatrix(m);
    }
    if (this.vertexLit) this.lightParts();
  }

  /** The parts' vertex colours from their normals as the head is turned now. */
  private lightParts() {
    this.head.updateMatrixWorld(true);
    for (const p of this.parts) {
      this.turn3.setFromMatrix4(this.turn.extractRotation(p.mesh.matrixWorld));
      const colour = p.mesh.geometry.getAttribute("color") as THREE.BufferAttribute;
      const normal = p.mesh.geometry.getAttribute("normal") as THREE.BufferAttribute;
      vertexLight(normal.array, p.live.used, this.turn3.elements, this.lights, colour.array as Float32Array);
      colour.needsUpdate = true;
    }
  }

  /** The whole drawing buffer as last drawn: RGBA rows, bottom row first (WebGL's order). */
  canvasPixels(): { width: number; height: number; rgba: Uint8Array } {
    const gl = this.renderer.getContext();
    const width = gl.drawingBufferWidth, height = gl.drawingBufferHeight;
    const rgba = new Uint8Array(4 * width * height);
    gl.readPixels(0, 0, width, height, gl.RGBA, gl.UNSIGNED_BYTE, rgba);
    return { width, height, rgba };
  }

  snapshotPixels(): Uint8Array {
    const gl = this.renderer.getContext();
    const px = new Uint8Array(4 * 64 * 64);
    gl.readPixels(
      Math.floor(gl.drawingBufferWidth / 2) - 32, Math.floor(gl.drawingBufferHeight / 2) - 32,
      64, 64, gl.RGBA, gl.UNSIGNED_BYTE, px,
    );
    return px;
  }
}
