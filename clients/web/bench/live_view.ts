// bench.live_view's page: the live view's Viewer alone, fed face shapes the way live results come
// (one per 1/30 s), so the browser's cost of drawing them is measured without the services.
import * as THREE from "three";
import { Viewer } from "../src/viewer";

interface Feed {
  frames: number[][];      // face shapes, model-frame cm (n*3)
  rotations: number[][];   // row-major model->camera (OpenCV)
  names: string[];
  weights: number[][];
}

const viewer = new Viewer(document.getElementById("canvas3d") as HTMLCanvasElement);
let timer = 0;

async function start(url: string, fed: Feed, fps = 30) {
  feed = fed;
  await viewer.load(url, {});
  viewer.setNames(fed.names);
  const frames = fed.frames.map((f) => Float32Array.from(f));
  let i = 0;
  window.clearInterval(timer);
  timer = window.setInterval(() => {
    const k = i++ % frames.length;
    viewer.update(frames[k], fed.rotations[k], fed.weights[k]);
  }, 1000 / fps);
}

let feed: Feed | null = null;

function stop() {
  window.clearInterval(timer);
}

/** Stops the feed on frame k (for a screenshot of a known shape). */
function show(k: number) {
  stop();
  if (feed) viewer.update(Float32Array.from(feed.frames[k]), feed.rotations[k], feed.weights[k]);
}

// Time spent in the Viewer's JavaScript per drawn frame (ms): applying a result, issuing the draw.
const spent = { apply: 0, render: 0 };
const proto = Viewer.prototype as unknown as Record<string, (...a: unknown[]) => unknown>;
for (const name of ["apply", "render"] as const) {
  const original = proto[name];
  proto[name] = function (this: unknown, ...a: unknown[]) {
    const t = performance.now();
    const r = original.apply(this, a);
    spent[name] += performance.now() - t;
    return r;
  };
}

Object.assign(window, { bench: { viewer, start, stop, show, spent, THREE } });
