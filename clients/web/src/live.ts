// A live session: webcam frames out as JPEG in protobuf, results in; paced so no queue builds up.
import { FramePacer, LatencyWindow, RateMeter } from "./metrics";
import {
  decodeServer, decodeVertices, encodeControl, encodeFrame, Mode, toNumber, type LiveResult,
} from "./proto";

export interface LiveCallbacks {
  onStart(names: string[], nVertices: number): void;
  onResult(result: LiveResult, vertices: Float32Array | null): void;
  onError(message: string, fatal: boolean): void;
  onEnd(reason: string): void;
}

export class LiveSession {
  private ws: WebSocket | null = null;
  private seq = 0;
  private timer: number | null = null;
  private canvas = document.createElement("canvas");
  // A CPU-backed canvas: every frame is read back (encoded), which a GPU-backed one would copy.
  private capture = this.canvas.getContext("2d", { willReadFrequently: true })!;
  readonly rate = new RateMeter();
  readonly latency = new LatencyWindow();
  private pacer = new FramePacer(3);
  dropped = 0;
  /** Results received so far. */
  results = 0;
  private encoding = 0;

  constructor(private url: string, private video: HTMLVideoElement, private cb: LiveCallbacks,
              private fps = 30, private maxWidth = 400) {}

  start() {
    const ws = new WebSocket(this.url);
    ws.binaryType = "arraybuffer";
    ws.onmessage = (ev) => this.onMessage(ev.data as ArrayBuffer);
    ws.onerror = () => this.cb.onError("Server unreachable: the live connection failed.", true);
    ws.onclose = (ev) => {
      this.stopTimer();
      if (ev.code !== 1000) this.cb.onEnd(ev.reason || "The live connection closed.");
    };
    ws.onopen = () => {
      this.timer = window.setInterval(() => void this.sendFrame(), 1000 / this.fps);
    };
    this.ws = ws;
  }

  stop() {
    this.stopTimer();
    this.ws?.close(1000, "client stopped");
    this.ws = null;
  }

  /** calibrate: the driver holds a neutral face; the service refits it over the next second.
   * shapeStyle "" keeps the session's caricature shape style. */
  control(strength: number, caricature: boolean, calibrate = false, shapeStyle = "") {
    if (this.ws?.readyState === WebSocket.OPEN) {
      this.ws.send(encodeControl(strength, caricature ? Mode.CARICATURE : Mode.REGULAR, calibrate, shapeStyle));
    }
  }

  private stopTimer() {
    if (this.timer !== null) window.clearInterval(this.timer);
    this.timer = null;
  }

  private async sendFrame() {
    const ws = this.ws, v = this.video;
    // Up to two encodes overlap: toBlob snapshots the canvas at call time and encodes off-thread.
    if (!ws || ws.readyState !== WebSocket.OPEN || this.encoding >= 2 || !v.videoWidth) return;
    const now = performance.now();
    if (!this.pacer.canSend(now)) return;
    this.encoding++;
    try {
      const scale = Math.min(1, this.maxWidth / v.videoWidth);
      const w = Math.round(v.videoWidth * scale), h = Math.round(v.videoHeight * scale);
      // Resizing a canvas reallocates it: only when the camera's size changes, not every frame.
      if (this.canvas.width !== w || this.canvas.height !== h) {
        this.canvas.width = w;
        this.canvas.height = h;
      }
      this.capture.drawImage(v, 0, 0, w, h);
      const blob = await new Promise<Blob | null>((r) => this.canvas.toBlob(r, "image/jpeg", 0.7));
      if (!blob) return;
      const bytes = new Uint8Array(await blob.arrayBuffer());
      const seq = ++this.seq;
      this.pacer.sent(seq, performance.now());
      ws.send(encodeFrame(seq, Date.now(), bytes, w, h));
    } finally {
      this.encoding--;
    }
  }

  private onMessage(data: ArrayBuffer) {
    const msg = decodeServer(data);
    if (msg.start) this.cb.onStart(msg.start.blendshape_names ?? [], msg.start.n_vertices ?? 0);
    if (msg.error) this.cb.onError(msg.error.message, !!msg.error.fatal);
    if (msg.end) this.cb.onEnd(msg.end.reason);
    const r = msg.result;
    if (!r) return;
    const now = performance.now();
    this.pacer.received(r.seq);
    this.results++;
    this.rate.tick(now);
    this.latency.add(Date.now() - toNumber(r.capture_ts_ms));
    this.dropped = toNumber(r.dropped);
    const verts = !r.lost && r.vertices?.length ? decodeVertices(r.vertices, r.vertex_encoding) : null;
    this.cb.onResult(r, verts);
  }
}
