// Records a live take: per-frame weights and head pose, in the format `magicmirror track --out`
// writes (and POST /v1/avatars/{id}/animation reads), so a take and an offline track are one schema.
import { toNumber, type LiveResult } from "./proto";

export interface TakeFrame {
  index: number;
  /** seconds from the take's first frame (capture time) */
  time: number;
  lost: boolean;
  /** one per name, in [0, 1]; null when the face was lost */
  weights: number[] | null;
  /** rotation 3×3 model -> OpenCV camera, translation cm; null when lost */
  pose: { rotation: number[][]; translation: number[] } | null;
}

export interface Take {
  fps: number;
  names: string[];
  frames: TakeFrame[];
}

const round = (x: number, digits: number) => Number(x.toFixed(digits));

export class Recorder {
  recording = false;
  private frames: TakeFrame[] = [];
  private t0: number | null = null;

  begin() {
    this.recording = true;
    this.frames = [];
    this.t0 = null;
  }

  add(r: LiveResult) {
    if (!this.recording) return;
    const t = toNumber(r.captureTsMs);
    if (this.t0 === null) this.t0 = t;
    const time = round((t - this.t0) / 1000, 4);
    const last = this.frames[this.frames.length - 1];
    if (last && time <= last.time) return; // a result for an older capture: the take moves forward only
    const rot = Array.from(r.rotation ?? []);
    const tracked = !r.lost && rot.length === 9;
    this.frames.push({
      index: this.frames.length, time, lost: !tracked,
      weights: tracked ? Array.from(r.weights ?? [], (w) => round(Math.min(1, Math.max(0, w)), 4)) : null,
      pose: tracked
        ? { rotation: [rot.slice(0, 3), rot.slice(3, 6), rot.slice(6, 9)].map((row) => row.map((x) => round(x, 6))),
            translation: Array.from(r.translation ?? [], (x) => round(x, 4)) }
        : null,
    });
  }

  end(names: string[]): Take {
    this.recording = false;
    const f = this.frames;
    const span = f.length > 1 ? f[f.length - 1].time - f[0].time : 0;
    return { fps: span > 0 ? round((f.length - 1) / span, 3) : 30, names, frames: f };
  }
}
