// Page wiring: sign-in, the gallery and the one chosen avatar every panel uses, creation,
// preview, live view, offline video jobs.
import { Api, ApiError, type Avatar } from "./api";
import { fragmentWithoutKey, signInKey, STORAGE_KEY } from "./auth";
import { CreatePanel } from "./create";
import { displayName, Gallery } from "./gallery";
import { LivePanel } from "./livepanel";
import type { PresetName } from "./presets";
import { Preview } from "./preview";
import { $, explain, say } from "./ui";
import { VideoPanel } from "./videopanel";
import { Viewer } from "./viewer";

const api = new Api(signInKey(location.hash, localStorage));
// The key stays in this browser (localStorage), not in the address bar, history or screenshots.
if (location.hash.includes("key=")) history.replaceState(null, "", location.pathname + location.search + fragmentWithoutKey(location.hash));

let avatars: Avatar[] = [];
let chosen: string | null = null;
let preview: Preview | null = null;
let viewer: Viewer | null = null;

function noWebgl(container: string) {
  const note = document.createElement("p");
  note.className = "error no-webgl";
  note.textContent = "The 3D view needs WebGL, which this browser cannot use here (turned off, or no graphics driver).";
  $(container).replaceChildren(note);
}
// Without WebGL the page still works: the 3D views say why they are empty, a live session still runs.
try { viewer = new Viewer($<HTMLCanvasElement>("canvas3d")); } catch { noWebgl("viewport"); }
try { preview = new Preview($<HTMLCanvasElement>("preview-canvas")); } catch { noWebgl("preview-view"); }

const gallery = new Gallery(api, $<HTMLUListElement>("gallery"), {
  onChoose: (id) => void choose(id),
  onDeleted: (id) => { if (chosen === id) chosen = null; void refresh(); },
  onRenamed: (updated) => {
    avatars = avatars.map((a) => (a.avatar_id === updated.avatar_id ? updated : a));
    showChosen();
  },
});
const create = new CreatePanel(api, async (id) => { chosen = id; await refresh(); await choose(id); });
const live = new LivePanel(api, viewer, () => chosen);
new VideoPanel(api, () => chosen);

function showSignedIn(signedIn: boolean) {
  $("signin-section").hidden = signedIn;
  for (const id of ["gallery-section", "create-section", "preview-section", "live-section", "video-section"]) $(id).hidden = !signedIn;
  $("sign-out").hidden = !signedIn;
  $("account-name").textContent = signedIn ? "Signed in" : "";
}

async function refresh() {
  try {
    avatars = await api.listAvatars();
  } catch (e) {
    if (e instanceof ApiError && e.status === 401) return signOut("The key was refused: sign in again.");
    return say(explain(e), true);
  }
  const ready = avatars.filter((a) => a.state === "ready");
  if (chosen && !ready.some((a) => a.avatar_id === chosen)) chosen = null;
  if (!chosen && ready.length) return choose(ready[0].avatar_id);
  gallery.render(avatars, chosen);
  $("gallery-empty").hidden = avatars.length > 0;
  showChosen();
  say(avatars.length ? `${avatars.length} avatar${avatars.length > 1 ? "s" : ""}.` : "No avatars yet: create one below.");
  if (avatars.some((a) => a.state === "building")) window.setTimeout(() => void refresh(), 3000);
}

function showChosen() {
  const a = avatars.find((x) => x.avatar_id === chosen);
  for (const span of document.querySelectorAll<HTMLElement>("[data-chosen]")) {
    span.textContent = a ? `Avatar: ${displayName(a)}` : "No avatar chosen: choose a ready one in the gallery";
  }
}

/** Makes `id` the avatar of the gallery, the preview, the live view and video jobs. */
async function choose(id: string) {
  chosen = id;
  gallery.render(avatars, chosen);
  $("gallery-empty").hidden = avatars.length > 0;
  showChosen();
  const a = avatars.find((x) => x.avatar_id === id);
  if (!preview || !a) return;
  const note = $("preview-note");
  note.textContent = "Loading the 3D preview…";
  try {
    const caricature = a.assets?.includes("caricature.glb") ? api.assetUrl(id, "caricature.glb") : null;
    await preview.load(api.assetUrl(id, "regular.glb"), caricature, { "X-API-Key": api.apiKey });
    note.textContent = preview.hasCaricature ? "" : "This avatar has no caricature (no translation weights for its face model): the regular face is shown.";
    applyPreviewControls();
  } catch (e) {
    note.textContent = `Could not load the 3D preview: ${explain(e)}`;
  }
}

function applyPreviewControls() {
  const rig = document.querySelector<HTMLInputElement>("input[name=preview-rig]:checked")?.value;
  const s = $<HTMLInputElement>("preview-strength");
  s.disabled = rig === "regular";
  $<HTMLOutputElement>("preview-strength-value").value = Number(s.value).toFixed(2);
  preview?.setStrength(rig === "regular" ? 0 : Number(s.value));
}
for (const radio of document.querySelectorAll<HTMLInputElement>("input[name=preview-rig]")) radio.onchange = applyPreviewControls;
$<HTMLInputElement>("preview-strength").oninput = applyPreviewControls;
for (const b of document.querySelectorAll<HTMLButtonElement>("#presets button")) {
  b.onclick = () => {
    for (const other of document.querySelectorAll("#presets button")) other.setAttribute("aria-pressed", String(other === b));
    preview?.setPreset(b.dataset.preset as PresetName);
  };
}

async function signIn(key: string) {
  api.setKey(key);
  showSignedIn(true);
  try {
    create.setLimits(await api.limits());
  } catch (e) {
    if (e instanceof ApiError && e.status === 401) return signOut("The key was refused: check it and sign in again.");
  }
  await refresh();
}

function signOut(message = "Signed out.") {
  live.stop(message, message !== "Signed out.");
  localStorage.removeItem(STORAGE_KEY);
  api.setKey("");
  chosen = null;
  avatars = [];
  showSignedIn(false);
  say(message, message !== "Signed out.");
  $<HTMLInputElement>("api-key").focus();
}

$<HTMLFormElement>("key-form").onsubmit = (ev) => {
  ev.preventDefault();
  const key = $<HTMLInputElement>("api-key").value.trim();
  localStorage.setItem(STORAGE_KEY, key);
  void signIn(key);
};
$<HTMLButtonElement>("sign-out").onclick = () => signOut();

(window as unknown as { mm: unknown }).mm = {
  viewer, preview, get live() { return live.live; }, get chosen() { return chosen; },
};
if (api.apiKey) void signIn(api.apiKey);
else { showSignedIn(false); say("Sign in with your API key to start."); }
