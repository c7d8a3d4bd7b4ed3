// boresim web page, part 1 of 5: helpers, the API client, forms. Plain JavaScript (ES2020) over the /v1/ API.
// Nothing here computes physics; it converts the units people use at the machine (mm, µm, Hz, %, N/mm², rpm) to
// the API's SI units and back, and shows results.
'use strict';
// The page is five classic scripts sharing one global scope, loaded in order by index.html (defer keeps it):
// common.js, safe-depth.js, jobs.js, recordings.js, main.js.

// ---------------------------------------------------------------- small helpers
const $ = (sel, root = document) => root.querySelector(sel);
const $$ = (sel, root = document) => Array.from(root.querySelectorAll(sel));
const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));
const PROPS = new Set(['value', 'checked', 'hidden', 'disabled', 'selected', 'htmlFor']);

/** Creates an element: el('td', {class: 'num', text: '3'}), el('ul', {}, child, [children]…). */
function el(tag, props = {}, ...kids) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(props)) {
    if (v === null || v === undefined || v === false) continue;
    if (k === 'class') e.className = v;
    else if (k === 'text') e.textContent = v;
    else if (k === 'dataset') Object.assign(e.dataset, v);
    else if (k.startsWith('on')) e.addEventListener(k.slice(2), v);
    else if (PROPS.has(k)) e[k] = v;
    else e.setAttribute(k, v === true ? '' : String(v));
  }
  e.append(...kids.flat().filter((c) => c !== null && c !== undefined && c !== false));
  return e;
}

const formatters = new Map();
/** A number with `digits` significant digits, '—' when missing. */
function fmt(x, digits = 4) {
  if (typeof x !== 'number' || !Number.isFinite(x)) return '—';
  if (!formatters.has(digits)) formatters.set(digits, new Intl.NumberFormat('en-US', { maximumSignificantDigits: digits }));
  return formatters.get(digits).format(x);
}
const um = (m) => fmt(m * 1e6);              // m → µm
const mm = (m) => fmt(m * 1e3);              // m → mm
const pct = (f, d = 3) => fmt(f * 100, d);   // fraction → %
const nPerUm = (nm) => fmt(nm * 1e-6);       // N/m → N/µm
const clean = (x) => Number(x.toPrecision(15)); // 112 * 1e-3 → 0.112, not 0.11200000000000002

function when(iso) {
  if (!iso) return '—';
  const d = new Date(iso);
  return d.toDateString() === new Date().toDateString() ? d.toLocaleTimeString() : d.toLocaleString();
}

/** A table of [label, value] pairs (value: text or a node), `perRow` pairs side by side. */
function kvTable(pairs, perRow = 1) {
  const cells = pairs.filter(Boolean).map(([k, v]) => [el('th', { scope: 'row', text: k }), el('td', {}, v)]);
  const rows = [];
  for (let i = 0; i < cells.length; i += perRow) rows.push(el('tr', {}, cells.slice(i, i + perRow).flat()));
  return el('table', { class: 'kv' }, el('tbody', {}, rows));
}

const numeric = (c) => typeof c === 'string' && /^[-+]?[\d,.]+(e[-+]?\d+)?( \(.*\))?$|^—$/.test(c);

/** Table rows of cells (text or nodes); numbers are right-aligned. */
const tableRows = (rows) => rows.map((r) => el('tr', {}, r.map((c) => el('td', { class: numeric(c) ? 'num' : null }, c))));

/** A data table: headers and rows of cells. */
function dataTable(headers, rows) {
  return el('table', { class: 'data' },
    el('thead', {}, el('tr', {}, headers.map((h) => el('th', { scope: 'col', text: h })))),
    el('tbody', {}, tableRows(rows)));
}

/** A closed <details> holding a long table. */
const more = (title, node) => el('details', { class: 'more' }, el('summary', { text: title }), node);

/** A <progress class="progress"> whose data-progress is the fraction done (what the browser test reads). */
function progressBar(fraction) {
  const bar = el('progress', { class: 'progress', max: '1' });
  setProgress(bar, fraction);
  return bar;
}
function setProgress(bar, fraction) {
  const f = Math.max(0, Math.min(1, Number(fraction) || 0));
  bar.value = f;
  bar.dataset.progress = String(f);
}

// ---------------------------------------------------------------- the API
const KEY_STORE = 'boresim.apiKey';
const apiKey = () => localStorage.getItem(KEY_STORE) || '';

class ApiError extends Error {
  constructor(status, problem) {
    super(problem.detail || problem.title || `HTTP ${status}`);
    this.status = status;
    this.problem = problem;
  }
}

/**
 * Calls the server. `json` is sent as JSON, `body` as is (a FormData or a string of JSON); `as` picks the
 * answer's reading: 'json' (default), 'text' or 'blob'. Non-2xx answers throw an ApiError carrying the problem
 * document. The API key goes on every /v1/ request.
 */
async function api(path, { method = 'GET', json, body, as = 'json' } = {}) {
  const headers = {};
  const key = apiKey();
  if (key && path.startsWith('/v1/')) headers.Authorization = `Bearer ${key}`;
  if (json !== undefined) body = JSON.stringify(json);
  if (typeof body === 'string') headers['Content-Type'] = 'application/json';
  let resp;
  try {
    resp = await fetch(path, { method, headers, body });
  } catch (e) {
    throw new ApiError(0, { title: 'Network error', detail: `the server cannot be reached (${e.message})` });
  }
  if (!resp.ok) {
    const text = await resp.text();
    let problem;
    try { problem = JSON.parse(text); } catch (_) { problem = { title: `HTTP ${resp.status}`, detail: text || resp.statusText }; }
    throw new ApiError(resp.status, problem);
  }
  const data = as === 'text' ? await resp.text() : as === 'blob' ? await resp.blob() : await resp.json();
  return { status: resp.status, headers: resp.headers, data };
}

/** Shows a problem (an ApiError or any Error) in `box`, marking the inputs of `form` whose data-pointer it names. */
function showProblem(box, err, form) {
  clearProblem(box, form);
  const p = err.problem || { detail: String(err.message || err) };
  box.append(el('p', { class: 'detail', text: p.detail || p.title || 'Request failed' }));
  const errors = p.errors || [];
  if (errors.length) box.append(fieldErrors(errors));
  if (form) {
    for (const e of errors) {
      if (typeof e.pointer !== 'string') continue;
      // "missing field `x`" at /bar names /bar/x
      const missing = /missing field `(\w+)`/.exec(e.reason);
      const target = missing ? `${e.pointer}/${missing[1]}` : e.pointer;
      for (const input of $$('[data-pointer]', form)) {
        const ptr = input.dataset.pointer;
        if (target === ptr || target.startsWith(`${ptr}/`)) {
          input.setAttribute('aria-invalid', 'true');
          input.title = e.reason;
        }
      }
    }
  }
  box.hidden = false;
}
/** The list of a problem's field errors: pointer (or parameter) and reason. */
function fieldErrors(errors) {
  return el('ul', { class: 'field-errors' }, errors.map((e) => {
    const where = e.pointer !== undefined && e.pointer !== null ? (e.pointer || '(the whole document)') : (e.parameter || '');
    return el('li', {}, el('code', { text: where }), ` ${e.reason}`);
  }));
}

function clearProblem(box, form) {
  box.replaceChildren();
  box.hidden = true;
  if (form) for (const i of $$('[aria-invalid]', form)) { i.removeAttribute('aria-invalid'); i.removeAttribute('title'); }
}

/** Turns server SVG text into an object URL for an <img> (never inserted as markup). */
const svgUrl = (text) => URL.createObjectURL(new Blob([text], { type: 'image/svg+xml' }));

/** Downloads a /v1/ resource with the auth header: fetch → blob → a temporary <a download>. */
async function download(url, filename) {
  const { data } = await api(url, { as: 'blob' });
  const href = URL.createObjectURL(data);
  const a = el('a', { href, download: filename || 'download' });
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(href), 10000);
}

// ---------------------------------------------------------------- form reading
/** The SI value of a number input (its value × data-scale), or null when empty. */
function num(idOrInput) {
  const input = typeof idOrInput === 'string' ? document.getElementById(idOrInput) : idOrInput;
  const raw = input.value.trim();
  return raw === '' ? null : clean(Number(raw) * Number(input.dataset.scale || 1));
}

/** Puts the SI values of the visible, enabled number inputs under `root` at their data-pointer paths in `doc`. */
function collect(root, doc) {
  for (const input of $$('input[type=number][data-pointer]', root)) {
    if (input.hidden || input.disabled) continue;
    const v = num(input);
    if (v === null) continue;
    const keys = input.dataset.pointer.split('/').slice(1);
    let o = doc;
    keys.forEach((k, i) => {
      if (i === keys.length - 1) o[k] = v;
      else o = o[k] ??= /^\d+$/.test(keys[i + 1]) ? [] : {};
    });
  }
  return doc;
}

/** Sets `obj[key] = value` unless the value is null. */
function put(obj, key, value) {
  if (value !== null && value !== undefined) obj[key] = value;
  return obj;
}
