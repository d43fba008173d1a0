// Page wiring: key, avatars, creation (upload or guided capture), live view, offline video jobs.
import { Api, ApiError, type Avatar } from "./api";
import { poseMatches, VIEW_TARGETS } from "./guidance";
import { LiveSession } from "./live";
import { Recorder } from "./recorder";
import { Viewer } from "./viewer";

const $ = <T extends HTMLElement>(id: string) => document.getElementById(id) as T;
const status = $<HTMLParagraphElement>("status");
const params = new URLSearchParams(location.search);
const api = new Api(params.get("key") ?? localStorage.getItem("mm-key") ?? "");
$<HTMLInputElement>("api-key").value = api.apiKey;

function say(message: string, error = false) {
  status.textContent = message;
  status.classList.toggle("error", error);
}

function explain(e: unknown): string {
  return e instanceof ApiError || e instanceof Error ? e.message : String(e);
}

// ---- avatars ----
let avatars: Avatar[] = [];
async function refreshAvatars() {
  if (!api.apiKey) return say("Enter your API key to start.");
  try {
    avatars = await api.listAvatars();
  } catch (e) {
    return say(explain(e), true);
  }
  const list = $<HTMLUListElement>("avatar-list");
  list.replaceChildren(...avatars.map((a) => {
    const li = document.createElement("li");
    li.textContent = `${a.avatar_id} — ${a.state} `;
    for (const name of ["caricature.glb", "regular.glb", "regular.obj", "texture.png"]) {
      if (!a.assets?.includes(name)) continue;
      const link = document.createElement("button");
      link.type = "button";
      link.textContent = name;
      link.onclick = () => download(api.assetUrl(a.avatar_id, name), name);
      li.append(link);
    }
    return li;
  }));
  const ready = avatars.filter((a) => a.state === "ready" || a.state === "done");
  for (const id of ["live-avatar", "video-avatar"]) {
    const sel = $<HTMLSelectElement>(id);
    const keep = sel.value;
    sel.replaceChildren(...ready.map((a) => new Option(a.avatar_id, a.avatar_id)));
    if (keep) sel.value = keep;
  }
  say(avatars.length ? `${avatars.length} avatar(s).` : "No avatars yet: create one below.");
}

async function download(url: string, name: string) {
  try {
    const blob = await api.asset(url.replace(api.base, ""));
    saveBlob(blob, name);
  } catch (e) {
    say(explain(e), true);
  }
}

function saveBlob(blob: Blob, name: string) {
  const a = document.createElement("a");
  a.href = URL.createObjectURL(blob);
  a.download = name;
  a.click();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
}

$<HTMLFormElement>("key-form").onsubmit = (ev) => {
  ev.preventDefault();
  api.setKey($<HTMLInputElement>("api-key").value.trim());
  localStorage.setItem("mm-key", api.apiKey);
  void refreshAvatars();
};

// ---- create: photos with per-photo checks ----
const photos: File[] = [];
const drop = $<HTMLDivElement>("drop-zone");
const photoInput = $<HTMLInputElement>("photo-input");

function addPhotos(files: Iterable<File>) {
  for (const f of files) {
    if (photos.length >= 7) {
      say("At most 7 photos: remove one to add another.", true);
      break;
    }
    photos.push(f);
    renderPhoto(f, photos.length);
  }
  $<HTMLButtonElement>("create-submit").disabled = photos.length < 3;
}

function renderPhoto(file: File, index: number) {
  const li = document.createElement("li");
  const img = document.createElement("img");
  img.src = URL.createObjectURL(file);
  img.alt = `Photo ${index}: ${file.name}`;
  const note = document.createElement("div");
  note.textContent = "checking…";
  li.append(img, note);
  $<HTMLUListElement>("photo-list").append(li);
  api.checkPhoto(file).then((c) => {
    note.textContent = c.face_found
      ? `face found, yaw ${Math.round(c.yaw_deg ?? 0)}°`
      : `Photo ${index}: ${c.message || "no face found"}`;
    note.classList.toggle("bad", !c.face_found);
  }, (e) => {
    note.textContent = `Photo ${index}: ${explain(e)}`;
    note.classList.add("bad");
  });
}

drop.onclick = () => photoInput.click();
drop.onkeydown = (ev) => { if (ev.key === "Enter" || ev.key === " ") photoInput.click(); };
drop.ondragover = (ev) => { ev.preventDefault(); drop.classList.add("over"); };
drop.ondragleave = () => drop.classList.remove("over");
drop.ondrop = (ev) => {
  ev.preventDefault();
  drop.classList.remove("over");
  addPhotos(ev.dataTransfer?.files ?? []);
};
photoInput.onchange = () => addPhotos(photoInput.files ?? []);

// ---- guided webcam capture ----
$<HTMLButtonElement>("capture-start").onclick = async () => {
  const video = $<HTMLVideoElement>("capture-video");
  const guide = $<HTMLSpanElement>("capture-guide");
  let stream: MediaStream;
  try {
    stream = await navigator.mediaDevices.getUserMedia({ video: { width: 1280, height: 720 } });
  } catch {
    return say("Camera permission denied or no camera: allow the camera, or drop photos instead.", true);
  }
  video.srcObject = stream;
  video.hidden = false;
  await video.play();
  for (const target of VIEW_TARGETS) {
    guide.textContent = target.prompt;
    for (let tries = 0; tries < 40; tries++) {
      await new Promise((r) => setTimeout(r, 400));
      const shot = await grab(video, `${target.name}.jpg`);
      try {
        const c = await api.checkPhoto(shot);
        if (c.face_found && poseMatches(target, c.yaw_deg ?? 99, c.pitch_deg ?? 99, 12)) {
          addPhotos([shot]);
          break;
        }
      } catch (e) {
        guide.textContent = explain(e);
      }
    }
  }
  guide.textContent = "Capture finished.";
  stream.getTracks().forEach((t) => t.stop());
  video.hidden = true;
};

async function grab(video: HTMLVideoElement, name: string): Promise<File> {
  const c = document.createElement("canvas");
  c.width = video.videoWidth;
  c.height = video.videoHeight;
  c.getContext("2d")!.drawImage(video, 0, 0);
  const blob = await new Promise<Blob>((r) => c.toBlob((b) => r(b!), "image/jpeg", 0.92));
  return new File([blob], name, { type: "image/jpeg" });
}

$<HTMLButtonElement>("create-submit").onclick = async () => {
  const bar = $<HTMLProgressElement>("job-progress");
  const stage = $<HTMLSpanElement>("job-stage");
  const ref = $<HTMLInputElement>("style-ref").files?.[0] ?? null;
  try {
    const { job_id } = await api.createAvatar(photos, { style: $<HTMLSelectElement>("style").value, reference: ref });
    bar.hidden = false;
    await api.waitForJob(job_id, (j) => {
      bar.value = j.progress;
      stage.textContent = `${j.state}: ${j.stage}`;
    });
    stage.textContent = "Avatar ready.";
    photos.length = 0;
    $<HTMLUListElement>("photo-list").replaceChildren();
    await refreshAvatars();
  } catch (e) {
    stage.textContent = explain(e);
    stage.classList.add("error");
  }
};

// ---- live ----
// Without WebGL (blocked, or no driver) the page still works: the 3D view says why it is empty
// and a live session still runs (weights, HUD, takes).
let viewer: Viewer | null = null;
try {
  viewer = new Viewer($<HTMLCanvasElement>("canvas3d"));
} catch {
  const note = document.createElement("p");
  note.id = "no-webgl";
  note.className = "error";
  note.textContent = "The 3D view needs WebGL, which this browser cannot use here (turned off, or no graphics driver).";
  $("viewport").replaceChildren(note);
}
const recorder = new Recorder();
let live: LiveSession | null = null;
let liveAvatar = "";
let names: string[] = [];
const strength = $<HTMLInputElement>("strength");
const caricature = $<HTMLInputElement>("mode-caricature");
const shapeStyle = $<HTMLSelectElement>("shape-style");
const sendControl = (calibrate = false) =>
  live?.control(Number(strength.value), caricature.checked, calibrate, shapeStyle.value);

$<HTMLButtonElement>("live-start").onclick = async () => {
  const id = $<HTMLSelectElement>("live-avatar").value;
  if (!id) return say("Create an avatar first (or wait until it is ready).", true);
  const webcam = $<HTMLVideoElement>("webcam");
  try {
    webcam.srcObject = await navigator.mediaDevices.getUserMedia({ video: { width: 640, height: 480 } });
    await webcam.play();
  } catch {
    return say("Camera permission denied or no camera.", true);
  }
  try {
    const v = viewer;
    await v?.load(api.assetUrl(id, "caricature.glb"), { "X-API-Key": api.apiKey })
      .catch(() => v.load(api.assetUrl(id, "regular.glb"), { "X-API-Key": api.apiKey }));
  } catch (e) {
    return say(`Could not load the avatar: ${explain(e)}`, true);
  }
  let url: string;
  try {
    url = await api.liveUrl(id, location);
  } catch (e) {
    return say(`Could not start the live session: ${explain(e)}`, true);
  }
  liveAvatar = id;
  live = new LiveSession(url, webcam, {
    onStart: (n) => {
      names = n;
      viewer?.setNames(n);
      say("Live.");
      sendControl();
    },
    onResult: (r, verts) => {
      if (!r.lost) viewer?.update(verts, r.rotation, r.weights);
      recorder.add(r);
      hud();
    },
    onError: (m, fatal) => say(m, fatal),
    onEnd: (reason) => { say(`Live session ended: ${reason}`, true); stopLive(); },
  });
  live.start();
  $<HTMLButtonElement>("live-stop").disabled = false;
  $<HTMLButtonElement>("record").disabled = false;
  $<HTMLButtonElement>("calibrate").disabled = false;
};

function hud() {
  if (!live) return;
  const now = performance.now();
  $("hud-fps").textContent = viewer ? `${viewer.drawn.rate(now).toFixed(1)} fps` : "no 3D view";
  $("hud-results").textContent = `${live.rate.rate(now).toFixed(1)} results/s`;
  $("hud-latency").textContent = `${Math.round(live.latency.percentile(50))} ms`;
  $("hud-dropped").textContent = `${live.dropped} dropped`;
}

function stopLive() {
  live?.stop();
  live = null;
  $<HTMLButtonElement>("live-stop").disabled = true;
  $<HTMLButtonElement>("calibrate").disabled = true;
}

$<HTMLButtonElement>("live-stop").onclick = stopLive;
$<HTMLButtonElement>("calibrate").onclick = () => {
  sendControl(true);
  say("Calibrating: hold a neutral face for a second.");
};
strength.oninput = () => {
  $<HTMLOutputElement>("strength-value").value = Number(strength.value).toFixed(2);
  sendControl();
};
caricature.onchange = () => sendControl();
shapeStyle.onchange = () => sendControl();

$<HTMLButtonElement>("record").onclick = () => {
  const btn = $<HTMLButtonElement>("record");
  if (!recorder.recording) {
    recorder.begin();
    btn.textContent = "Stop recording";
    return;
  }
  const take = recorder.end(names);
  btn.textContent = "Record take";
  // The take plays on the rig the live view showed at its end: caricature or regular, the slider's
  // strength, the selected shape style.
  const avatarId = liveAvatar, rig = caricature.checked ? "caricature" : "regular", level = Number(strength.value);
  const style = shapeStyle.value;
  const glb = document.createElement("button");
  glb.id = "take-glb";
  glb.textContent = `take animation (${take.frames.length} frames, GLB)`;
  glb.onclick = async () => {
    glb.disabled = true;
    try {
      saveBlob(await api.takeAnimation(avatarId, take, rig, level, style), "take.glb");
    } catch (e) {
      say(`Could not make the take's GLB: ${explain(e)}`, true);
    } finally {
      glb.disabled = false;
    }
  };
  const json = document.createElement("button");
  json.id = "take-json";
  json.textContent = `take weights (${take.frames.length} frames, JSON)`;
  json.onclick = () => saveBlob(new Blob([JSON.stringify(take)], { type: "application/json" }), "take.json");
  $<HTMLDivElement>("downloads").replaceChildren(glb, json);
};

// ---- offline video ----
$<HTMLButtonElement>("video-submit").onclick = async () => {
  const file = $<HTMLInputElement>("video-input").files?.[0];
  const id = $<HTMLSelectElement>("video-avatar").value;
  const stage = $<HTMLSpanElement>("video-stage");
  const bar = $<HTMLProgressElement>("video-progress");
  if (!file || !id) return say("Choose an avatar and a video file.", true);
  try {
    const { job_id } = await api.submitVideo(id, file);
    bar.hidden = false;
    await api.waitForJob(job_id, (j) => { bar.value = j.progress; stage.textContent = `${j.state}: ${j.stage}`; });
    const mp4 = await api.asset(`/v1/jobs/${job_id}/assets/preview.mp4`);
    const player = $<HTMLVideoElement>("video-result");
    player.src = URL.createObjectURL(mp4);
    player.hidden = false;
    stage.textContent = "Done.";
  } catch (e) {
    stage.textContent = explain(e);
    stage.classList.add("error");
  }
};

(window as unknown as { mm: unknown }).mm = { viewer, get live() { return live; } };
void refreshAvatars();
