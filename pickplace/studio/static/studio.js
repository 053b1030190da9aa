// Shared by the studio's pages: the token, the JSON API, class colours and the nav bar.
// Plain script (no modules, no build step): it defines one global, `Studio`.
"use strict";

const Studio = (() => {
  // The token, when the studio has one, comes with the page's own address and goes with every
  // call: as a Bearer header for fetches, as ?token= for what loads by URL (images, links).
  const token = new URLSearchParams(location.search).get("token");

  function withToken(url) {
    if (!token) return url;
    return url + (url.includes("?") ? "&" : "?") + "token=" + encodeURIComponent(token);
  }

  // One API call: the parsed JSON, or an Error whose message is the API's own {"error"} text
  // (pages show it verbatim), with .status set.
  async function api(path, method = "GET", body = undefined) {
    const headers = {};
    if (token) headers.Authorization = "Bearer " + token;
    const init = { method, headers };
    if (body !== undefined) {
      headers["Content-Type"] = "application/json";
      init.body = JSON.stringify(body);
    }
    let r;
    try {
      r = await fetch(path, init);
    } catch (e) {
      const err = new Error("the studio does not answer (" + e.message + ")");
      err.status = 0;
      throw err;
    }
    let data = null;
    try { data = await r.json(); } catch (e) { data = null; }
    if (!r.ok) {
      const err = new Error((data && data.error) || `${r.status} ${r.statusText}`);
      err.status = r.status;
      throw err;
    }
    return data;
  }

  function frameUrl(split, name) {
    return "/api/frames/" + encodeURIComponent(split) + "/" + encodeURIComponent(name);
  }

  function imageUrl(split, name) {
    return withToken("/image/" + encodeURIComponent(split) + "/" + encodeURIComponent(name));
  }

  function editorUrl(key, extra = "") {
    return withToken("/editor?frame=" + encodeURIComponent(key) + extra);
  }

  // CAP red, RES blue, OTHER grey; any other class the next colour of a palette, by its index.
  const FIXED = { CAP: "#e53935", RES: "#1e88e5", OTHER: "#9e9e9e" };
  const PALETTE = ["#43a047", "#fb8c00", "#8e24aa", "#00acc1", "#c0ca33", "#6d4c41",
                   "#d81b60", "#3949ab", "#00897b"];
  let classes = [];

  function setClasses(list) { classes = list.slice(); }

  function colour(cls) {
    if (cls in FIXED) return FIXED[cls];
    if (cls === null || cls === undefined) return "#ffffff";
    const free = classes.filter(c => !(c in FIXED));
    const i = free.indexOf(cls);
    if (i >= 0) return PALETTE[i % PALETTE.length];
    let h = 0;  // a class not in the dataset (a typo in a label file): still one stable colour
    for (const ch of String(cls)) h = (h * 31 + ch.charCodeAt(0)) >>> 0;
    return PALETTE[h % PALETTE.length];
  }

  // The nav bar at the start of <header>: links to the three pages, the current one marked.
  const NAV_CSS = "#nav{display:flex;gap:4px;margin-right:8px}" +
    "#nav a{color:#cfd8dc;text-decoration:none;padding:3px 9px;border-radius:3px}" +
    "#nav a:hover{background:#37474f}#nav a.current{background:#455a64;color:#fff}";

  // The pages this server has: the dataset's three without a dataset left out, the cell's two
  // with page=cell (GET /api/pages says which).
  const PAGES = [["frames", "/", "Frames"], ["editor", "/editor", "Editor"],
                 ["review", "/review", "Review"], ["cell", "/cell", "Cell"],
                 ["calibrate", "/calibrate", "Calibrate"]];

  async function nav(current) {
    const header = document.querySelector("header");
    const style = document.createElement("style");
    style.textContent = NAV_CSS;
    document.head.append(style);
    const bar = document.createElement("nav");
    bar.id = "nav";
    header.prepend(bar);
    let have = ["frames", "editor", "review"];
    try { have = (await api("/api/pages")).pages; } catch (e) { /* an older server: the three */ }
    for (const [page, url, text] of PAGES) {
      if (!have.includes(page)) continue;
      const a = document.createElement("a");
      a.href = withToken(url);
      a.textContent = text;
      a.dataset.page = page;
      if (page === current) a.className = "current";
      bar.append(a);
    }
  }

  // Whether a key event should drive the page (not while typing in a text field).
  function typing(e) {
    const t = e.target;
    return t && (t.tagName === "TEXTAREA" || t.isContentEditable ||
                 (t.tagName === "INPUT" && !["checkbox", "radio", "button"].includes(t.type)));
  }

  // Who is working: kept in the browser, sent with every save and decision.
  function who() { return localStorage.getItem("studio.who") || ""; }
  function setWho(v) { localStorage.setItem("studio.who", v); }

  // The cell's pages: this tab's id (the server lets one tab control the arm and tells the
  // others so) goes with every call; an error keeps the API's JSON (a confirmation to ask for).
  const client = sessionStorage.getItem("cell.client") ||
    (crypto.randomUUID ? crypto.randomUUID() : String(Math.random()).slice(2));
  sessionStorage.setItem("cell.client", client);

  async function cell(path, method = "GET", body = undefined) {
    const headers = { "X-Cell-Client": client };
    if (token) headers.Authorization = "Bearer " + token;
    const init = { method, headers };
    if (body !== undefined) {
      headers["Content-Type"] = "application/json";
      init.body = JSON.stringify(body);
    }
    const r = await fetch(path, init);
    let data = null;
    try { data = await r.json(); } catch (e) { data = null; }
    if (!r.ok) {
      const err = new Error((data && data.error) || r.statusText);
      err.data = data;
      err.status = r.status;
      throw err;
    }
    return data;
  }

  return { token, withToken, api, frameUrl, imageUrl, editorUrl, setClasses, colour, nav,
           typing, who, setWho, cell };
})();
