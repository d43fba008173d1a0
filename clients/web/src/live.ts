// A live session: webcam frames out as JPEG in protobuf, results in; paced so no queue builds up.
// A socket that drops (not closed by us, not ended by the server) is reopened with backoff.
import { FramePacer, LatencyWindow, RateMeter } from "./metrics";
import {
  decodeServer, decodeVertices, downscaledSize, encodeControl, encodeFrame, Mode, toNumber, type LiveResult,
} from "./proto";

export interface LiveCallbacks {
  onStart(names: string[], nVertices: number): void;
  onResult(result: LiveResult, vertices: Float32Array | null): void;
  onError(message: string, fatal: boolean): void;
  onEnd(reason: string): void;
  onReconnecting(attempt: number, inMs: number): void;
}

/** Delay before reconnect attempt `attempt` (1-based): 0.5 s doubling to 8 s; null past `max`. */
export function reconnectDelay(attempt: number, max = 6): number | null {
  return attempt > max ? null : Math.min(8000, 500 * 2 ** (attempt - 1));
}

export class LiveSession {
  private ws: WebSocket | null = null;
  private seq = 0;
  private timer: number | null = null;
  private retry: number | null = null;
  private canvas = document.createElement("canvas");
  // A CPU-backed canvas: every frame is read back (encoded), which a GPU-backed one would copy.
  private capture = this.canvas.getContext("2d", { willReadFrequently: true })!;
  readonly rate = new RateMeter();
  readonly latency = new LatencyWindow();
  private pacer = new FramePacer(3);
  private stopped = false;
  private ended = false;
  private attempts = 0;
  private controls = { strength: 1, mode: Mode.CARICATURE, shapeStyle: "" };
  dropped = 0;
  /** Results received so far (over reconnects). */
  results = 0;
  /** Times the socket was reopened after it dropped. */
  reconnects = 0;
  /** The strength and mode the server applied to the latest result. */
  lastStrength = NaN;
  lastMode = 0;
  private encoding = 0;
  private downscale = 1; // the last result's maxDownscale

  /** url: makes the socket's URL for each connection (a one-time ticket each: api.liveUrl). */
  constructor(private url: () => Promise<string>, private video: HTMLVideoElement, private cb: LiveCallbacks,
              private fps = 30, private maxWidth = 400) {}

  /** The open socket (null between reconnects). */
  get socket(): WebSocket | null {
    return this.ws;
  }

  async start() {
    let url: string;
    try {
      url = await this.url();
    } catch (e) {
      const why = `could not open the live session: ${e instanceof Error ? e.message : String(e)}`;
      if (this.reconnects > 0) this.scheduleRetry(why);  // a dropped network: keep trying
      else this.cb.onError(why, true);
      return;
    }
    if (this.stopped) return;
    const ws = new WebSocket(url);
    ws.binaryType = "arraybuffer";
    ws.onmessage = (ev) => this.onMessage(ev.data as ArrayBuffer);
    ws.onclose = (ev) => this.onClose(ws, ev);
    ws.onopen = () => {
      this.sendControl();
      this.timer = window.setInterval(() => void this.sendFrame(), 1000 / this.fps);
    };
    this.ws = ws;
  }

  stop() {
    this.stopped = true;
    this.stopTimer();
    if (this.retry !== null) window.clearTimeout(this.retry);
    this.ws?.close(1000, "client stopped");
    this.ws = null;
  }

  /** shapeStyle "" keeps the session's caricature shape style. */
  control(strength: number, caricature: boolean, shapeStyle = "") {
    this.controls = { strength, mode: caricature ? Mode.CARICATURE : Mode.REGULAR, shapeStyle };
    this.sendControl();
  }

  /** The driver holds a neutral face: the service refits it over the next second (it also does
   * this in each session's first second). */
  calibrate() {
    this.sendControl(true);
  }

  private sendControl(calibrate = false) {
    if (this.ws?.readyState === WebSocket.OPEN) {
      this.ws.send(encodeControl(this.controls.strength, this.controls.mode, calibrate, this.controls.shapeStyle));
    }
  }

  private onClose(ws: WebSocket, ev: CloseEvent) {
    if (ws !== this.ws) return;
    this.stopTimer();
    this.ws = null;
    if (this.stopped || this.ended) return;
    this.scheduleRetry(ev.reason);
  }

  private scheduleRetry(reason: string) {
    const delay = reconnectDelay(++this.attempts);
    if (delay === null) {
      this.cb.onEnd(reason || "The live connection was lost and did not come back.");
      return;
    }
    this.cb.onReconnecting(this.attempts, delay);
    this.retry = window.setTimeout(() => {
      this.retry = null;
      if (this.stopped) return;
      this.reconnects++;
      void this.start();
    }, delay);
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
      const fw = Math.round(v.videoWidth * scale), fh = Math.round(v.videoHeight * scale);
      // a big face needs fewer pixels: the service says how much smaller the frame may go
      const [w, h] = downscaledSize(fw, fh, this.downscale);
      // Resizing a canvas reallocates it: only when the camera's size changes, not every frame.
      if (this.canvas.width !== w || this.canvas.height !== h) {
        this.canvas.width = w;
        this.canvas.height = h;
      }
      this.capture.drawImage(v, 0, 0, w, h);
      const blob = await new Promise<Blob | null>((r) => this.canvas.toBlob(r, "image/jpeg", 0.7));
      if (!blob || ws.readyState !== WebSocket.OPEN) return;
      const bytes = new Uint8Array(await blob.arrayBuffer());
      const seq = ++this.seq;
      this.pacer.sent(seq, performance.now());
      ws.send(encodeFrame(seq, Date.now(), bytes, w, h, fw, fh));
    } finally {
      this.encoding--;
    }
  }

  private onMessage(data: ArrayBuffer) {
    const msg = decodeServer(data);
    switch (msg.case) {
      case "start":
        this.attempts = 0;
        this.downscale = 1; // a new owner has no face tracked yet
        this.cb.onStart(msg.value.blendshapeNames, msg.value.nVertices);
        return;
      case "error":
        if (msg.value.fatal) this.ended = true;
        this.cb.onError(msg.value.message, msg.value.fatal);
        return;
      case "end":
        this.ended = true;
        this.cb.onEnd(msg.value.reason);
        return;
      case "result":
        this.onResult(msg.value);
    }
  }

  private onResult(r: LiveResult) {
    const now = performance.now();
    this.pacer.received(r.seq);
    this.results++;
    this.rate.tick(now);
    this.latency.add(Date.now() - toNumber(r.captureTsMs));
    this.dropped = toNumber(r.dropped);
    this.lastStrength = r.strength;
    this.lastMode = r.mode;
    this.downscale = r.lost ? 1 : r.maxDownscale;
    const verts = !r.lost && r.vertices.length ? decodeVertices(r.vertices, r.vertexEncoding) : null;
    this.cb.onResult(r, verts);
  }
}
