// Sign-in: the key from the link `make run` prints (in the URL fragment, #key=..., which the
// browser never sends to a server), else the one this browser kept, else none (the form asks).

export const STORAGE_KEY = "mm-key";

export interface KeyStore {
  getItem(key: string): string | null;
  setItem(key: string, value: string): void;
  removeItem(key: string): void;
}

/** The key in a URL fragment such as "#key=abc" (other fragment parameters are kept apart). */
export function keyFromFragment(hash: string): string | null {
  const params = new URLSearchParams(hash.replace(/^#/, ""));
  const key = params.get("key")?.trim();
  return key ? key : null;
}

/** The fragment without its key, e.g. "#key=abc&x=1" -> "#x=1", "#key=abc" -> "". */
export function fragmentWithoutKey(hash: string): string {
  const params = new URLSearchParams(hash.replace(/^#/, ""));
  params.delete("key");
  const rest = params.toString();
  return rest ? `#${rest}` : "";
}

/** The key to use: a link's key (then kept) wins over the kept one. */
export function signInKey(hash: string, store: KeyStore): string {
  const fromLink = keyFromFragment(hash);
  if (fromLink) {
    store.setItem(STORAGE_KEY, fromLink);
    return fromLink;
  }
  return store.getItem(STORAGE_KEY) ?? "";
}
