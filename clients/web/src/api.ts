// REST client for the gateway's /v1 API. Types come from the OpenAPI schema (src/gen/openapi.ts,
// generated). Every failure becomes an ApiError whose message is meant for the user.
import type { components } from "./gen/openapi";

type Schemas = components["schemas"];
export type Avatar = Schemas["AvatarView"];
export type Job = Schemas["JobView"];
export type PhotoCheck = Schemas["PhotoCheck"];
export type Limits = Schemas["Limits"];

export class ApiError extends Error {
  constructor(message: string, readonly status: number) {
    super(message);
  }
}

export async function errorMessage(res: Response): Promise<string> {
  try {
    const body = await res.json();
    const detail = body?.detail ?? body?.error ?? body?.message;
    if (typeof detail === "string") return detail;
    if (Array.isArray(detail)) return detail.map((d) => d.msg ?? String(d)).join("; ");
  } catch {
    /* not JSON */
  }
  if (res.status === 401) return "The API key was refused: check it and try again.";
  if (res.status === 404) return "Not found (it may have been deleted).";
  return `The server answered ${res.status}.`;
}

const UNREACHABLE = "Server unreachable: check your connection; retrying may help.";

export class Api {
  constructor(
    private key: string,
    readonly base = "",
    private fetchImpl: typeof fetch = (...a) => fetch(...a),
  ) {}

  setKey(key: string) {
    this.key = key;
  }

  get apiKey() {
    return this.key;
  }

  private async request(path: string, init: RequestInit = {}): Promise<Response> {
    const headers = new Headers(init.headers);
    headers.set("X-API-Key", this.key);
    let res: Response;
    try {
      res = await this.fetchImpl(this.base + path, { ...init, headers });
    } catch {
      throw new ApiError(UNREACHABLE, 0);
    }
    if (!res.ok) throw new ApiError(await errorMessage(res), res.status);
    return res;
  }

  async json<T>(path: string, init: RequestInit = {}): Promise<T> {
    return (await this.request(path, init)).json() as Promise<T>;
  }

  limits() {
    return this.json<Limits>("/v1/limits");
  }

  listAvatars() {
    return this.json<Schemas["AvatarList"]>("/v1/avatars").then((r) => r.avatars);
  }

  getAvatar(id: string) {
    return this.json<Avatar>(`/v1/avatars/${encodeURIComponent(id)}`);
  }

  renameAvatar(id: string, name: string) {
    const body: Schemas["AvatarPatch"] = { name };
    return this.json<Avatar>(`/v1/avatars/${encodeURIComponent(id)}`, {
      method: "PATCH", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body),
    });
  }

  deleteAvatar(id: string) {
    return this.request(`/v1/avatars/${encodeURIComponent(id)}`, { method: "DELETE" });
  }

  createAvatar(photos: File[], options: { style: string; seed?: number; reference?: File | null }) {
    const form = new FormData();
    photos.forEach((p) => form.append("photos", p, p.name));
    if (options.reference) {
      form.append("style", "reference");
      form.append("reference", options.reference, options.reference.name);
    } else {
      form.append("style", options.style);
    }
    if (options.seed !== undefined) form.append("seed", String(options.seed));
    return this.json<Schemas["AvatarCreated"]>("/v1/avatars", { method: "POST", body: form });
  }

  checkPhoto(photo: File) {
    const form = new FormData();
    form.append("photo", photo, photo.name);
    return this.json<PhotoCheck>("/v1/photos/check", { method: "POST", body: form });
  }

  getJob(id: string) {
    return this.json<Job>(`/v1/jobs/${encodeURIComponent(id)}`);
  }

  /** Uploads with progress (fetch cannot report upload progress; XMLHttpRequest can). */
  submitVideo(avatarId: string, video: File, onProgress: (fraction: number) => void): Promise<Schemas["JobCreated"]> {
    const form = new FormData();
    form.append("video", video, video.name);
    return new Promise((resolve, reject) => {
      const xhr = new XMLHttpRequest();
      xhr.open("POST", `${this.base}/v1/avatars/${encodeURIComponent(avatarId)}/videos`);
      xhr.setRequestHeader("X-API-Key", this.key);
      xhr.upload.onprogress = (ev) => { if (ev.lengthComputable) onProgress(ev.loaded / ev.total); };
      xhr.onerror = () => reject(new ApiError(UNREACHABLE, 0));
      xhr.onload = async () => {
        const res = new Response(xhr.responseText, { status: xhr.status });
        if (xhr.status >= 200 && xhr.status < 300) resolve(await res.json());
        else reject(new ApiError(await errorMessage(res), xhr.status));
      };
      xhr.send(form);
    });
  }

  /** A recorded take (weights JSON) played on the avatar's rig (caricature at `strength`, in
   * `shapeStyle` when one is given, or the regular face): the animated GLB. */
  async takeAnimation(avatarId: string, take: object, rig: "caricature" | "regular", strength = 1,
    shapeStyle = ""): Promise<Blob> {
    const res = await this.request(`/v1/avatars/${encodeURIComponent(avatarId)}/animation`, {
      method: "POST",
      headers: { "Content-Type": "application/json" },
      body: JSON.stringify({ ...take, rig, strength, ...(shapeStyle ? { shape_style: shapeStyle } : {}) }),
    });
    return res.blob();
  }

  async asset(path: string): Promise<Blob> {
    return (await this.request(path)).blob();
  }

  assetPath(avatarId: string, name: string) {
    return `/v1/avatars/${encodeURIComponent(avatarId)}/assets/${encodeURIComponent(name)}`;
  }

  assetUrl(avatarId: string, name: string) {
    return this.base + this.assetPath(avatarId, name);
  }

  jobAssetPath(jobId: string, name: string) {
    return `/v1/jobs/${encodeURIComponent(jobId)}/assets/${encodeURIComponent(name)}`;
  }

  /** The live WebSocket URL with a one-time ticket (POST /v1/live/tickets, key in its header):
   * browsers cannot set WebSocket headers, and a key in a URL ends up in server and proxy logs. */
  async liveUrl(avatarId: string, location: { protocol: string; host: string }): Promise<string> {
    const { ticket } = await this.json<{ ticket: string }>("/v1/live/tickets", { method: "POST" });
    const scheme = location.protocol === "https:" ? "wss:" : "ws:";
    const host = this.base ? new URL(this.base).host : location.host;
    return `${scheme}//${host}/v1/avatars/${encodeURIComponent(avatarId)}/live?ticket=${encodeURIComponent(ticket)}`;
  }

  /** Polls a job until done or failed, reporting each change; rejects with the job's error. */
  async waitForJob(id: string, onUpdate: (job: Job) => void, intervalMs = 500): Promise<Job> {
    for (;;) {
      const job = await this.getJob(id);
      onUpdate(job);
      if (job.state === "done") return job;
      if (job.state === "failed") throw new ApiError(job.error ?? "The job failed.", 422);
      await new Promise((r) => setTimeout(r, intervalMs));
    }
  }
}
