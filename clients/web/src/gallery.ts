// The gallery: one card per avatar (thumbnail, editable name, created time, status or failure
// reason, choose, delete, every asset as a download).
import type { Api, Avatar } from "./api";
import { el, explain, saveBlob, say } from "./ui";

export const THUMBNAILS = ["render_caricature.png", "render_front.png"];

export function displayName(a: Avatar): string {
  return a.name || `Avatar of ${new Date(a.created_at * 1000).toLocaleDateString()}`;
}

export interface GalleryHandlers {
  onChoose(id: string): void;
  onDeleted(id: string): void;
  onRenamed(avatar: Avatar): void;
}

export class Gallery {
  private thumbs = new Map<string, string>(); // avatar id -> object URL of its thumbnail

  constructor(private api: Api, private list: HTMLUListElement, private handlers: GalleryHandlers) {}

  private cards = new Map<string, { data: string; li: HTMLLIElement }>();

  /** Shows the avatars; a card whose avatar did not change is kept as it is (a name being typed
   * survives the re-render that choosing another avatar or a refresh does). */
  render(avatars: Avatar[], chosen: string | null) {
    const next = new Map<string, { data: string; li: HTMLLIElement }>();
    for (const a of avatars) {
      const data = JSON.stringify(a), kept = this.cards.get(a.avatar_id);
      next.set(a.avatar_id, kept && kept.data === data ? kept : { data, li: this.card(a) });
      this.markChosen(next.get(a.avatar_id)!.li, a.avatar_id === chosen);
    }
    this.cards = next;
    this.list.replaceChildren(...[...next.values()].map((c) => c.li));
  }

  private markChosen(li: HTMLLIElement, chosen: boolean) {
    li.classList.toggle("chosen", chosen);
    const choose = li.querySelector<HTMLButtonElement>(".choose")!;
    choose.textContent = chosen ? "Chosen" : "Choose";
    choose.setAttribute("aria-pressed", String(chosen));
  }

  private card(a: Avatar): HTMLLIElement {
    const li = el("li", { className: `card ${a.state}` });
    li.dataset.avatar = a.avatar_id;
    const img = el("img", { className: "thumb", alt: `Caricature of ${displayName(a)}`, width: 160, height: 160 });
    void this.thumbnail(a, img);
    const name = el("input", { className: "name", value: a.name ?? "", placeholder: displayName(a), maxLength: 80 });
    name.setAttribute("aria-label", "Avatar name");
    name.onchange = () => void this.rename(a, name);
    name.onkeydown = (ev) => { if (ev.key === "Enter") name.blur(); };
    const when = el("time", { dateTime: new Date(a.created_at * 1000).toISOString() },
                    new Date(a.created_at * 1000).toLocaleString());
    const state = el("p", { className: `state ${a.state}` }, a.state === "failed"
      ? `Failed: ${a.error ?? "no reason given"}` : a.state === "ready" ? "Ready" : "Building…");
    const choose = el("button", { type: "button", className: "choose", disabled: a.state !== "ready" }, "Choose");
    choose.onclick = () => this.handlers.onChoose(a.avatar_id);
    li.append(img, name, when, state, el("div", { className: "row" }, choose, this.deleteButton(a)), this.downloads(a));
    return li;
  }

  private async thumbnail(a: Avatar, img: HTMLImageElement) {
    const name = THUMBNAILS.find((n) => a.assets?.includes(n));
    if (!name) return img.classList.add("none");
    let url = this.thumbs.get(a.avatar_id + name);
    if (!url) {
      try {
        url = URL.createObjectURL(await this.api.asset(this.api.assetPath(a.avatar_id, name)));
      } catch {
        return img.classList.add("none");
      }
      this.thumbs.set(a.avatar_id + name, url);
    }
    img.src = url;
  }

  private async rename(a: Avatar, input: HTMLInputElement) {
    try {
      const updated = await this.api.renameAvatar(a.avatar_id, input.value);
      input.value = updated.name ?? "";
      this.handlers.onRenamed(updated);
      say(`Renamed to “${displayName(updated)}”.`);
    } catch (e) {
      say(`Could not rename: ${explain(e)}`, true);
    }
  }

  private deleteButton(a: Avatar): HTMLElement {
    const ask = el("button", { type: "button", className: "quiet delete" }, "Delete");
    const box = el("span", { className: "confirm" }, ask);
    ask.onclick = () => {
      const yes = el("button", { type: "button", className: "danger" }, "Delete for good");
      const no = el("button", { type: "button", className: "quiet" }, "Keep");
      no.onclick = () => { box.replaceChildren(ask); ask.focus(); };
      yes.onclick = async () => {
        yes.disabled = true;
        try {
          await this.api.deleteAvatar(a.avatar_id);
          say(`Deleted “${displayName(a)}”.`);
          this.handlers.onDeleted(a.avatar_id);
        } catch (e) {
          yes.disabled = false;
          say(`Could not delete: ${explain(e)}`, true);
        }
      };
      box.replaceChildren(yes, no);
      yes.focus();
    };
    return box;
  }

  private downloads(a: Avatar): HTMLElement {
    const assets = a.assets ?? [];
    const details = el("details", { className: "downloads" }, el("summary", {}, `Downloads (${assets.length})`));
    const ul = el("ul");
    for (const name of assets) {
      const b = el("button", { type: "button", className: "link" }, name);
      b.onclick = async () => {
        try {
          saveBlob(await this.api.asset(this.api.assetPath(a.avatar_id, name)), name);
        } catch (e) {
          say(explain(e), true);
        }
      };
      ul.append(el("li", {}, b));
    }
    details.append(ul);
    return details;
  }
}
