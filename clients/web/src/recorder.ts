// Records a live take: per-frame weights and pose, exported as JSON (the offline job's format).
import { toNumber, type LiveResult } from "./proto";

export interface Take {
  names: string[];
  frames: { seq: number; time_ms: number; lost: boolean; rotation: number[]; translation: number[]; weights: number[] }[];
}

export class Recorder {
  recording = false;
  private frames: Take["frames"] = [];
  private t0 = 0;

  begin() {
    this.recording = true;
    this.frames = [];
    this.t0 = 0;
  }

  add(r: LiveResult, _vertices: Float32Array | null) {
    if (!this.recording) return;
    const t = toNumber(r.capture_ts_ms);
    if (!this.t0) this.t0 = t;
    this.frames.push({
      seq: r.seq, time_ms: t - this.t0, lost: r.lost,
      rotation: Array.from(r.rotation ?? []), translation: Array.from(r.translation ?? []),
      weights: Array.from(r.weights ?? []),
    });
  }

  end(names: string[]): Take {
    this.recording = false;
    return { names, frames: this.frames };
  }
}
