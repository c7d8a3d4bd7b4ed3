// boresim web page, part 2 of 5: the safe-depth form (loaded after common.js; see index.html for the order).
'use strict';

// ================================================================ Safe depth
let sdPlotUrl = null;

function sdModeRow(f = '', k = '', z = '', dir = '0') {
  const i = $('#sd-modes-table tbody').children.length;
  const cell = (name, value, scale, label) => el('td', {}, el('input', {
    type: 'number', step: 'any', value, class: name, 'aria-label': `mode ${i + 1} ${label}`, dataset: { scale },
  }));
  const row = el('tr', {},
    cell('m-f', f, '1', 'natural frequency in Hz'), cell('m-k', k, '1e6', 'stiffness in N/µm'),
    cell('m-z', z, '1e-2', 'damping ratio in %'), cell('m-dir', dir, '1', 'direction in degrees'),
    el('td', {}, el('button', { type: 'button', class: 'small remove', 'aria-label': `remove mode ${i + 1}`, text: '×',
      onclick: () => { row.remove(); sdRenumberModes(); } })));
  $('#sd-modes-table tbody').append(row);
  sdRenumberModes();
}
function sdRenumberModes() {
  $$('#sd-modes-table tbody tr').forEach((row, i) => {
    for (const [cls, key] of [['m-f', 'natural_frequency_hz'], ['m-k', 'stiffness_n_m'], ['m-z', 'damping_ratio'], ['m-dir', 'direction_deg']]) {
      $(`.${cls}`, row).dataset.pointer = `/modes/${i}/${key}`;
    }
  });
}

function sdSyncForm() {
  const explicit = $('#sd-source-modes').checked;
  $('#sd-bar-fields').hidden = explicit;
  $('#sd-modes-fields').hidden = !explicit;
  const damper = $('#sd-damper');
  damper.disabled = explicit;
  $('#sd-damper-note').hidden = !explicit;
  $('#sd-damper-fields').hidden = explicit || !damper.checked;
  const byRpm = $('#sd-speed-n').checked;
  for (const e of $$('#sd-form .vc')) e.hidden = byRpm;
  for (const e of $$('#sd-form .n')) e.hidden = !byRpm;
  $('#sd-clamp-length').disabled = $('#sd-winkler').disabled = $('#sd-clamp-kind').value === 'rigid';
}

/** The POST /v1/safe-depth document of the form, in SI units (each input's data-pointer says where it goes). */
function sdRequest() {
  const doc = {};
  if ($('#sd-source-modes').checked) {
    collect($('#sd-modes-table'), doc);
  } else {
    collect($('#sd-bar-fields'), doc);
    if ($('#sd-clamp-kind').value === 'rigid') doc.clamp = { kind: 'rigid' };
    if (doc.modal_damping !== undefined) doc.modal_damping = [doc.modal_damping];
    if ($('#sd-damper').checked) {
      collect($('#sd-damper-fields'), doc);
      const range = doc.damper_sweep && doc.damper_sweep.frequency_ratio;
      if (range) doc.damper_sweep.frequency_ratio = { from: 0.85, to: 1.1, ...range };
    }
  }
  return collect($('#sd-cutting-fields'), doc);
}

async function sdSubmit(ev) {
  ev.preventDefault();
  const form = $('#sd-form');
  const box = $('#sd-errors');
  const button = $('#sd-submit');
  clearProblem(box, form);
  button.disabled = true;
  try {
    const req = sdRequest();
    // A damper whose ζ_eq is not known yet: 202 with the sweep job; wait for it, then ask again.
    for (let round = 0; ; round++) {
      const r = await api('/v1/safe-depth?plots=true', { method: 'POST', json: req });
      if (r.status !== 202) { sdRender(r.data, req); break; }
      if (round >= 5) throw new ApiError(0, { detail: 'the damper sweep succeeded but the answer is still pending' });
      await sdWait(r.data);
    }
  } catch (e) {
    showProblem(box, e, form);
  } finally {
    $('#sd-progress').hidden = true;
    button.disabled = false;
  }
}

/** Polls the damper's sweep job of a 202 answer until it has succeeded (throws when it fails). */
async function sdWait(pending) {
  const box = $('#sd-progress');
  const text = $('#sd-progress-text');
  const bar = $('#sd-progress-bar');
  box.hidden = false;
  let job = pending.job;
  for (;;) {
    const parts = job.parts ? ` — ${job.parts.done} of ${job.parts.total} parts` : '';
    text.replaceChildren(`Computing the damper's equivalent damping ζ_eq (${job.status}${parts}). Job `,
      el('a', { href: `#jobs/${job.id}`, text: job.id.slice(0, 8) }), '.');
    box.dataset.jobId = job.id;
    setProgress(bar, job.progress);
    if (job.status === 'succeeded') return;
    if (job.status === 'failed' || job.status === 'cancelled') {
      const why = job.error ? `: ${job.error.message}` : '';
      throw new ApiError(0, { detail: `the damper sweep ${job.status}${why}`, errors: job.error?.errors || [] });
    }
    await sleep(1000);
    job = (await api(job.links.self)).data;
  }
}

function sdRender(doc, req) {
  const bore = req.cutting.bore_diameter_m;
  const vc = (rpm) => (bore ? fmt(rpm * Math.PI * bore) : '—');
  const depth = $('#sd-safe-depth');
  depth.replaceChildren(`${fmt(doc.safe_depth_m * 1e3, 3)} mm`, el('span', { class: 'sub', text: ` (${fmt(doc.safe_depth_m * 1e6, 3)} µm)` }));
  depth.dataset.valueM = String(doc.safe_depth_m);
  const modes = (doc.modes || []).map((m, i) => `${i + 1}: ${fmt(m.natural_frequency_hz)} Hz, ${nPerUm(m.stiffness_n_m)} N/µm, ζ ${pct(m.damping_ratio)} %`);
  $('#sd-numbers').replaceWith(Object.assign(kvTable([
    ['Spindle speed', `${fmt(doc.spindle_speed_rpm)} rpm` + (bore ? ` (v_c ${vc(doc.spindle_speed_rpm)} m/min)` : '')],
    ['Stability limit at this speed', `${mm(doc.limit_depth_m)} mm (${um(doc.limit_depth_m)} µm)`],
    ['Safety factor', fmt(doc.safety_factor)],
    ['Limiting lobe', String(doc.limiting_lobe)],
    ['Chatter frequency', `${fmt(doc.chatter_frequency_hz)} Hz`],
    ['a_lim,min (any speed)', `${mm(doc.min_depth_m)} mm (${um(doc.min_depth_m)} µm)`],
    typeof doc.zeta_eq === 'number' && ['Damper ζ_eq (mode 1)', `${pct(doc.zeta_eq)} %` +
      (doc.zeta_eq_basis === 'peak_search_upper_95' ? ' (safe side: 95 % bound of the peak)' : '')],
  ], 2), { id: 'sd-numbers' }));
  $('#sd-modes').textContent = modes.length ? `Modes: ${modes.join('; ')}` : '';
  const kinds = { nearest_peak_below: 'nearest lobe peak below', nearest_peak_above: 'nearest lobe peak above', deepest_in_range: 'deepest in the range' };
  $('#sd-better tbody').replaceChildren(...tableRows((doc.better_speeds || []).map((b) => [kinds[b.kind] || b.kind,
    fmt(b.spindle_speed_rpm), vc(b.spindle_speed_rpm), um(b.safe_depth_m), um(b.limit_depth_m), fmt(b.chatter_frequency_hz), String(b.lobe_index)])));
  if (sdPlotUrl) URL.revokeObjectURL(sdPlotUrl);
  sdPlotUrl = null;
  const img = $('#sd-plot');
  const svg = doc.plots && doc.plots.lobes;
  if (svg) {
    sdPlotUrl = svgUrl(svg);
    img.src = sdPlotUrl;
  } else {
    img.removeAttribute('src');
  }
  img.hidden = $('#sd-plot-caption').hidden = !svg;
  $('#sd-result').hidden = false;
}

function sdInit() {
  sdModeRow('725.15', '0.8524', '0.45', '0');
  $('#sd-add-mode').addEventListener('click', () => sdModeRow());
  for (const e of $$('#sd-form input[type=radio], #sd-damper, #sd-clamp-kind')) e.addEventListener('change', sdSyncForm);
  $('#sd-form').addEventListener('submit', sdSubmit);
  sdSyncForm();
}
