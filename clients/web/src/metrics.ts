// Small, tested pieces of the live loop: rate meter, latency window, frame pacer, present queue.

/** Results per second over a sliding window of timestamps (ms). */
export class RateMeter {
  private stamps: number[] = [];
  constructor(private windowMs = 2000) {}

  tick(now: number) {
    this.stamps.push(now);
    while (this.stamps.length && this.stamps[0] < now - this.windowMs) this.stamps.shift();
  }

  rate(now: number): number {
    const recent = this.stamps.filter((t) => t >= now - this.windowMs);
    if (recent.length < 2) return 0;
    const span = (recent[recent.length - 1] - recent[0]) / 1000;
    return span > 0 ? (recent.length - 1) / span : 0;
  }
}

/** Percentiles of the last `size` latency samples (ms). */
export class LatencyWindow {
  private samples: number[] = [];
  constructor(private size = 120) {}

  add(ms: number) {
    this.samples.push(ms);
    if (this.samples.length > this.size) this.samples.shift();
  }

  percentile(p: number): number {
    if (!this.samples.length) return NaN;
    const sorted = [...this.samples].sort((a, b) => a - b);
    const i = Math.min(sorted.length - 1, Math.max(0, Math.ceil((p / 100) * sorted.length) - 1));
    return sorted[i];
  }
}

/** Sends at most `maxInFlight` frames without a result, so a slow server never builds a queue. */
export class FramePacer {
  private inFlight = new Map<number, number>();
  constructor(private maxInFlight = 2, private timeoutMs = 1000) {}

  canSend(now: number): boolean {
    for (const [seq, t] of this.inFlight) if (now - t > this.timeoutMs) this.inFlight.delete(seq);
    return this.inFlight.size < this.maxInFlight;
  }

  sent(seq: number, now: number) {
    this.inFlight.set(seq, now);
  }

  /** A result for `seq` also settles every older frame (the server drops stale ones). */
  received(seq: number) {
    for (const s of [...this.inFlight.keys()]) if (s <= seq) this.inFlight.delete(s);
  }
}

/** Results waiting for the screen: at most one is shown per animation frame, so two results that
 * arrive within one display refresh are both seen (one frame apart) instead of the first being
 * drawn over; past `depth` the oldest is dropped, so waiting never adds more than `depth` frames. */
export class PresentQueue<T> {
  private items: T[] = [];
  dropped = 0;
  constructor(private depth = 2) {}

  push(item: T) {
    this.items.push(item);
    while (this.items.length > this.depth) {
      this.items.shift();
      this.dropped++;
    }
  }

  take(): T | undefined {
    return this.items.shift();
  }

  get size() {
    return this.items.length;
  }
}
