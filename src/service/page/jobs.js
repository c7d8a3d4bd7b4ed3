// boresim web page, part 3 of 5: one job's result view and the job list (after common.js).
'use strict';

// ================================================================ Job result view
const DAMPING_METHODS = ['modal_fit', 'parametric', 'log_decrement', 'hilbert_envelope', 'half_power'];
const METHOD_NAMES = { modal_fit: 'modal fit', parametric: 'parametric', log_decrement: 'log decrement', hilbert_envelope: 'Hilbert envelope', half_power: 'half power' };

/** The key numbers of a result, per kind, in user units. */
const SUMMARIES = {
  modal: (r) => [
    kvTable([
      ['Static tip stiffness', `${nPerUm(r.static_tip_stiffness_n_m)} N/µm`],
      ['Bar mass', `${fmt(r.mass_kg)} kg`],
      ['Total length / clamped', `${mm(r.total_length_m)} mm / ${mm(r.clamp_length_m)} mm`],
    ]),
    dataTable(['mode', 'f [Hz]', 'tip modal stiffness [N/µm]', 'tip modal mass [g]', 'Φ(tip)'],
      r.modes.map((m) => [String(m.number), fmt(m.frequency_hz, 6), nPerUm(m.tip_modal_stiffness_n_m),
        fmt(m.tip_modal_mass_kg * 1e3), fmt(m.tip_phi)])),
  ],
  frf_sweep: (r) => {
    const f1 = r.model && r.model.natural_frequencies_hz ? r.model.natural_frequencies_hz[0] : NaN;
    const p = r.peak;
    const s = r.standard_peak;
    return [
      kvTable([
        p && ['ζ_eq (impact damper)', `${pct(p.zeta_eq)} %`],
        r.peak_search && ['ζ_eq, safe side (95 % bound)', `${pct(r.peak_search.zeta_eq_safe)} %`],
        r.peak_search && ['Peak search', `${r.peak_search.runs} runs, ${r.peak_search.members_at_peak} members at the peak` +
          (r.peak_search.target_met ? '' : ' (standard-error target not met)')],
        r.sdof_fit && ['SDOF fit ζ (shape diagnostic)', `${pct(r.sdof_fit.zeta_eq)} %`],
        p && ['Peak gain |G|max', fmt(p.gain)],
        p && ['Peak at Ω/ω1', `${fmt(p.frequency_ratio)} (${fmt(p.frequency_ratio * f1)} Hz)`],
        s && ['Standard bar ζ', `${pct(s.zeta_eq)} %`],
        s && ['Standard bar peak gain', fmt(s.gain)],
        typeof r.zeta_ratio === 'number' && ['ζ ratio (damper / standard)', fmt(r.zeta_ratio)],
        ['Ensemble', String(r.ensemble)],
      ]),
      more(`All ${r.points.length} points`, dataTable(['Ω/ω1', 'f [Hz]', 'gain', 'RMS x [µm]', 'standard gain'],
        r.points.map((pt) => [fmt(pt.frequency_ratio), fmt(pt.frequency_hz), fmt(pt.gain && pt.gain.mean),
          um(pt.rms_x_m ? pt.rms_x_m.mean : NaN), fmt(pt.standard_gain)]))),
    ];
  },
  forced_response: (r) => {
    const impacts = (r.members || []).map((m) => m.impacts);
    return [kvTable([
      ['Excitation', `${fmt(r.excitation_frequency_hz)} Hz (Ω/ω1 = ${fmt(r.frequency_ratio)})`],
      ['Tip RMS x', `${um(r.rms_x_m.mean)} µm`],
      ['Tip RMS y', `${um(r.rms_y_m.mean)} µm`],
      ['Gain', fmt(r.gain)],
      ['Impacts', impacts.length ? impacts.join(', ') : '—'],
      r.energy && ['Energy balance error', `${fmt(r.energy.balance_relative_error * 100, 2)} %`],
    ])];
  },
  parametric_map: (r) => {
    const names = r.axes.map((a) => a.parameter);
    const where = (c) => names.map((n, i) => `${n} = ${fmt(c.values[i])}`).join(', ');
    const cellRows = (label, c) => c && [
      [label, where(c)],
      ['… peak RMS x', `${um(c.peak_rms_x_m)} µm at Ω/ω1 = ${fmt(c.peak_frequency_ratio)}`],
      ['… peak gain', fmt(c.peak_gain)],
      ['… ζ_eq', `${pct(c.zeta_eq)} %`],
    ];
    const best = r.cells[r.best_rms_cell];
    const bestZ = r.cells[r.best_zeta_cell];
    return [
      kvTable([...cellRows('Lowest peak RMS', best), ...(r.best_zeta_cell !== r.best_rms_cell ? cellRows('Highest ζ_eq', bestZ) : [])]),
      more(`All ${r.cells.length} cells`, dataTable([...names, 'peak RMS x [µm]', 'peak gain', 'ζ_eq [%]'],
        r.cells.map((c) => [...c.values.map((v) => fmt(v)), um(c.peak_rms_x_m), fmt(c.peak_gain), pct(c.zeta_eq)]))),
    ];
  },
  stability: (r) => {
    const b = r.band;
    const lo = b && b.monte_carlo_depth_m[0];
    const lowest = lo && lo.reduce((a, v) => Math.min(a, v), Infinity);
    const pc = (p) => `${fmt(100 * p)} %`;
    return [
      kvTable([
        ['a_lim,min', `${mm(r.min_depth_m)} mm (${um(r.min_depth_m)} µm)`],
        ['Chatter frequency at the minimum', `${fmt(r.min_depth_chatter_frequency_hz)} Hz`],
        ['Lobes', String((r.lobes || []).length)],
        b && ['Uncertainty band', `${b.probabilities.map(pc).join(', ')} quantiles at ${b.spindle_speed_rpm.length} speeds, ${b.draws} draws (seed ${b.seed})`],
        b && [`Lowest ${pc(b.probabilities[0])} limit (Monte Carlo)`, `${um(lowest)} µm`],
      ]),
      dataTable(['mode', 'f [Hz]', 'k [N/µm]', 'ζ [%]', 'direction [°]', ...(b ? ['σ f [Hz]', 'σ k [N/µm]', 'σ ζ [%]'] : [])],
        (r.modes || []).map((m, i) => {
          const u = m.uncertainty || {};
          return [String(i + 1), fmt(m.natural_frequency_hz), nPerUm(m.stiffness_n_m), pct(m.damping_ratio), fmt(m.direction_deg),
            ...(b ? [fmt(u.natural_frequency_hz || 0), nPerUm(u.stiffness_n_m || 0), pct(u.damping_ratio || 0)] : [])];
        })),
      b ? more(`Band at ${b.spindle_speed_rpm.length} speeds`, dataTable(['n [rpm]', 'nominal [µm]',
        ...b.probabilities.map((p) => `MC ${pc(p)} [µm]`), ...b.probabilities.map((p) => `linearised ${pc(p)} [µm]`)],
      b.spindle_speed_rpm.map((n, s) => [fmt(n), um(b.nominal_depth_m[s]),
        ...b.monte_carlo_depth_m.map((q) => um(q[s])), ...b.linearised_depth_m.map((q) => um(q[s]))]))) : null,
    ];
  },
  cutting: (r) => [
    el('p', { class: 'verdict', text: `${r.verdict} (${r.verdict_basis.replace(/_/g, ' ')})` }),
    kvTable([
      ['Cut', `a_p ${mm(r.depth_of_cut_m)} mm, f ${mm(r.feed_m_per_rev)} mm/rev, ${fmt(r.spindle_speed_rpm)} rpm`],
      r.growth && ['Growth rate of the regenerative mode', `${fmt(r.growth.rate_per_s)} ± ${fmt(r.growth.std_error_per_s, 2)} 1/s`],
      typeof r.chatter_frequency_hz === 'number' && ['Dominant frequency', `${fmt(r.chatter_frequency_hz)} Hz`],
      ['RMS acceleration (settled)', `${fmt(r.rms_acceleration_m_s2)} m/s² (shop-floor limit ${fmt(r.rms_acceleration_limit_m_s2)}: ${r.shop_floor_chatter ? 'above' : 'below'})`],
      ['Out of the cut (settled)', `${fmt(100 * r.out_of_cut_fraction, 3)} %`],
      r.linear && ['Linear limit at this speed', `${um(r.linear.limit_depth_m)} µm (a/a_lim = ${fmt(r.linear.depth_ratio)}, lobe ${r.linear.lobe_index})`],
      r.linear && typeof r.linear.root_growth_rate_per_s === 'number' && ['Characteristic root Re s', `${fmt(r.linear.root_growth_rate_per_s)} 1/s at ${fmt(r.linear.root_frequency_hz)} Hz`],
      ['Damper in the cut', { none: 'no damper', balls: 'the balls simulated in the bar', zeta_eq: 'mode 1 at the damper’s ζ_eq' }[r.damper_model] || r.damper_model],
      r.balls && ['Balls (settled half)', `${r.balls.impacts_settled} impacts, touching ${fmt(100 * r.balls.contact_fraction_settled, 3)} % of the time; ${r.balls.steps} steps, smallest ${fmt(r.balls.min_step_s * 1e6, 3)} µs`],
      ['Simulated', r.balls ? `${fmt(r.duration_s)} s, error-controlled steps` : `${fmt(r.duration_s)} s, ${r.steps_per_revolution} steps per revolution`],
    ]),
  ],
  cutting_scan: (r) => [
    kvTable([
      ['Cells', `${r.spindle_speed_rpm.length} speeds × ${r.depth_of_cut_m.length} depths`],
      ['Chattering cells', String(r.cells.filter((c) => c.verdict === 'chatter').length)],
    ]),
    dataTable(['n [rpm]', 'simulated limit [µm]', 'stable ≤ [µm]', 'chatter ≥ [µm]', 'linear limit [µm]'],
      r.boundary.map((b) => [fmt(b.spindle_speed_rpm), b.depth_m ? um(b.depth_m) : '—',
        b.stable_depth_m ? um(b.stable_depth_m) : '—', b.chatter_depth_m ? um(b.chatter_depth_m) : '—',
        b.linear_limit_m ? um(b.linear_limit_m) : '—'])),
  ],
  overhang_limit: (r) => [
    kvTable([
      ['Longest stable overhang (linear)', r.longest_stable_linear_m ? `${mm(r.longest_stable_linear_m)} mm` : 'none listed'],
      ['Longest stable overhang (simulated)', r.longest_stable_simulated_m ? `${mm(r.longest_stable_simulated_m)} mm` : 'none listed'],
      ['Limiting', r.limiting],
      ['Cut', `a_p ${mm(r.depth_of_cut_m)} mm at ${fmt(r.spindle_speed_rpm)} rpm`],
    ]),
    dataTable(['L/D', 'balls', 'f1 [Hz]', 'ζ1 [%]', 'linear limit [µm]', 'margin', 'simulated', 'RMS acc. [m/s²]'],
      r.cases.map((c) => [fmt(c.length_to_diameter), c.balls ? String(c.balls) : '—', fmt(c.modes[0].natural_frequency_hz),
        pct(c.modes[0].damping_ratio), c.linear_limit_m ? um(c.linear_limit_m) : '—',
        typeof c.linear_margin === 'number' ? fmt(c.linear_margin) : '—',
        `${c.simulated_verdict} (${c.simulated_verdict_basis.replace(/_/g, ' ')})`, fmt(c.rms_acceleration_m_s2)])),
    el('p', { class: 'note', text: r.simulation_note }),
  ],
  recording_analysis: (r) => r.recordings.flatMap((rec) => {
    const damping = (m) => {
      const k = DAMPING_METHODS.find((name) => m.damping[name] && m.damping[name].valid);
      return k ? `${pct(m.damping[k].damping_ratio)} (${METHOD_NAMES[k]})` : '—';
    };
    return [
      el('h4', { class: 'rec-name', text: uploadName(rec.file), dataset: { ref: rec.file } }),
      kvTable([
        ['Kind', rec.kind], ['Hits', String(rec.hits)],
        typeof rec.sample_rate_hz === 'number' && ['Sample rate', `${fmt(rec.sample_rate_hz, 6)} Hz`],
        rec.cutting && ['Cutting: acceleration RMS', `${fmt(rec.cutting.accel_rms_m_s2)} m/s² (threshold ${fmt(rec.cutting.threshold_rms_m_s2)}): ${rec.cutting.stable ? 'stable' : 'chatter'}`],
        rec.cutting && ['Cutting: dominant frequency', `${fmt(rec.cutting.dominant_frequency_hz)} Hz`],
      ]),
      rec.modes.length ? dataTable(['mode', 'f [Hz]', '± [Hz]', 'ζ [%]', 'k [N/µm]'], rec.modes.map((m, i) => [
        String(i + 1), fmt(m.frequency_hz.value, 6), fmt(m.frequency_hz.std_uncertainty, 2), damping(m),
        m.stiffness ? nPerUm(m.stiffness.modal_stiffness_n_m) : '—'])) : el('p', { class: 'note', text: 'No mode found.' }),
      rec.warnings.length ? el('ul', { class: 'warnings' }, rec.warnings.map((w) => el('li', { text: w.message }))) : null,
    ];
  }),
  reconcile: (r) => [
    el('p', { class: 'verdict', text: r.verdict }),
    r.chosen.length ? kvTable([['Chosen', r.chosen.join(', ')]]) : null,
    r.findings.length ? el('ul', { class: 'findings' }, r.findings.map((f) => el('li', { text: f }))) : null,
    r.comparisons.length ? more('Measured and model frequencies', dataTable(['record', 'mode', 'measured [Hz]', 'model [Hz]', 'after [Hz]'],
      r.comparisons.map((c) => [c.record, String(c.mode), fmt(c.measured_hz, 6), fmt(c.baseline_hz, 6), fmt(c.after_hz, 6)]))) : null,
    el('p', { class: 'note', text: r.validation }),
  ],
};

/** One job's status, key numbers, plots and exports, polled while it is unfinished. */
class JobView {
  constructor(host) {
    this.host = host;
    this.id = null;
    this.timer = null;
    this.urls = [];
    this.generation = 0;
    this.active = true;
    this.inFlight = false;
    this.finished = false;
  }

  open(id) {
    if (id === this.id) { this.resume(); return; }
    this.close();
    this.id = id;
    this.finished = false;
    const h = this.host;
    h.dataset.jobId = id;
    h.dataset.state = 'loading';
    h.hidden = false;
    h.replaceChildren(el('p', { class: 'note', text: `Loading job ${id} …` }));
    this.resume();
  }

  close() {
    clearTimeout(this.timer);
    this.timer = null;
    this.generation++;
    for (const u of this.urls) URL.revokeObjectURL(u);
    this.urls = [];
    this.id = null;
    this.host.replaceChildren();
    this.host.hidden = true;
    for (const k of ['jobId', 'status', 'state']) delete this.host.dataset[k];
  }

  pause() { this.active = false; clearTimeout(this.timer); this.timer = null; }

  resume() { this.active = true; this.schedule(0); }

  /** One poll chain at a time: none while a request is in flight, a timer is set, or nothing is left to poll. */
  schedule(ms) {
    if (!this.id || this.finished || !this.active || this.timer || this.inFlight) return;
    this.timer = setTimeout(() => { this.timer = null; this.poll(); }, ms);
  }

  async poll() {
    const gen = this.generation;
    this.inFlight = true;
    try {
      await this.pollOnce(gen);
    } catch (e) { // a document the view cannot show: say so rather than leave a rejected promise
      this.finished = true;
      this.host.dataset.state = 'error';
      this.host.append(el('div', { class: 'problem' }, el('p', { text: `This job cannot be shown: ${e.message}` })));
    } finally {
      this.inFlight = false;
      this.schedule(gen === this.generation ? 1000 : 0);
    }
  }

  async pollOnce(gen) {
    let job;
    try {
      job = (await api(`/v1/jobs/${encodeURIComponent(this.id)}`)).data;
    } catch (e) {
      if (gen !== this.generation) return;
      this.finished = true;
      this.host.dataset.state = 'error';
      this.host.replaceChildren(el('div', { class: 'problem' }, el('p', { text: e.message })));
      return;
    }
    if (gen !== this.generation) return;
    this.renderHeader(job);
    if (job.status === 'succeeded') {
      this.finished = true;
      await this.loadResult(job, gen);
    } else if (job.status === 'failed' || job.status === 'cancelled') {
      this.finished = true;
      if (job.error) this.body.append(jobError(job.error));
      else this.body.append(el('p', { text: 'The job was cancelled before it finished.' }));
      this.host.dataset.state = 'ready';
    }
  }

  renderHeader(job) {
    const h = this.host;
    h.dataset.status = job.status;
    const status = job.status + (job.cancel_requested && job.status === 'running' ? ' (cancel requested)' : '');
    const meta = kvTable([
      ['Job', el('code', { text: job.id })],
      ['Status', el('span', { class: `status status-${job.status}`, text: status })],
      ['Progress', el('span', {}, progressBar(job.progress), ` ${fmt(job.progress * 100, 3)} % (${job.parts.done} of ${job.parts.total} parts)`)],
      job.attempts > 1 && ['Attempts', String(job.attempts)],
      ['Submitted', when(job.created_at)],
      job.finished_at && ['Finished', when(job.finished_at)],
    ]);
    this.body = el('div', { class: 'job-body' });
    const cancellable = (job.status === 'queued' || job.status === 'running') && !job.cancel_requested;
    const cancel = cancellable && el('button', { type: 'button', class: 'cancel small', text: 'Cancel job', onclick: () => cancelJob(job.id) });
    h.replaceChildren(...[el('h3', { text: `${job.kind} job` }), meta, cancel, this.body].filter(Boolean));
  }

  async loadResult(job, gen) {
    const base = `/v1/jobs/${encodeURIComponent(job.id)}`;
    let result, plots, exports;
    try {
      [result, plots, exports] = await Promise.all([
        api(`${base}/result`).then((r) => r.data),
        api(`${base}/plots`).then((r) => r.data.plots || []),
        api(`${base}/exports`).then((r) => r.data.exports || []),
      ]);
    } catch (e) {
      if (gen !== this.generation) return;
      this.body.append(el('div', { class: 'problem' }, el('p', { text: `Could not load the result: ${e.message}` })));
      this.host.dataset.state = 'error';
      return;
    }
    if (gen !== this.generation) return;
    const summary = SUMMARIES[job.kind];
    try {
      this.body.append(el('section', { class: 'summary' }, summary ? summary(result) : el('p', { text: 'No summary for this kind.' })));
    } catch (e) {
      this.body.append(el('p', { class: 'note', text: `The summary could not be shown (${e.message}); see the exports.` }));
    }
    const naming = nameUploads(this.body);
    const figures = el('div', { class: 'plots' });
    this.body.append(figures);
    const loads = plots.map(async (p) => {
      const img = el('img', { class: 'plot', alt: p.title || p.name, dataset: { plotName: p.name } });
      figures.append(el('figure', {}, img, el('figcaption', { text: p.title || p.name })));
      try {
        const svg = (await api(p.url, { as: 'text' })).data;
        if (gen !== this.generation) return;
        const url = svgUrl(svg);
        this.urls.push(url);
        img.src = url;
        await img.decode();
      } catch (e) {
        img.dataset.failed = 'true';
        this.note(`Plot ${p.name} could not be shown: ${e.message}`);
      }
    });
    if (exports.length) {
      this.body.append(el('h4', { text: 'Downloads' }), el('ul', { class: 'exports' }, exports.map((x) => el('li', {},
        el('a', { class: 'export', href: x.url, download: x.filename, dataset: { format: x.format }, text: x.title,
          onclick: (ev) => { ev.preventDefault(); download(x.url, x.filename).catch((e) => this.note(`Download failed: ${e.message}`)); } }),
        el('span', { class: 'note', text: ` ${x.filename}` })))));
    }
    await Promise.all([...loads, naming]);
    if (gen === this.generation) this.host.dataset.state = 'ready';
  }

  note(text) { if (this.body) this.body.append(el('p', { class: 'note', text })); }
}

function jobError(err) {
  const details = err.details ? Object.entries(err.details).map(([k, v]) => [k, typeof v === 'object' ? JSON.stringify(v) : String(v)]) : [];
  return el('div', { class: 'problem job-error' },
    el('p', { class: 'detail' }, el('strong', { text: `${err.code}: ` }), err.message),
    (err.errors || []).length ? fieldErrors(err.errors) : null,
    details.length ? kvTable(details) : null);
}

// ================================================================ Jobs list
const jobView = new JobView($('#job-view'));
let jobsTimer = null;
let jobsInFlight = false;
let jobsOn = false;
let examplesLoaded = false;

function jobRow(job) {
  const row = el('tr', { class: 'job-row', tabindex: '0', dataset: { jobId: job.id } },
    el('td', { class: 'kind', title: job.id }), el('td', { class: 'created' }), el('td', { class: 'status' }),
    el('td', { class: 'prog' }, progressBar(0), el('span', { class: 'pct' })), el('td', { class: 'act' }));
  const open = () => { location.hash = `#jobs/${job.id}`; };
  row.addEventListener('click', (ev) => { if (!ev.target.closest('button')) open(); });
  row.addEventListener('keydown', (ev) => { if (ev.key === 'Enter' && ev.target === row) open(); });
  return row;
}

function updateJobRow(row, job) {
  row.dataset.status = job.status;
  $('.kind', row).textContent = job.kind;
  $('.created', row).textContent = when(job.created_at);
  $('.status', row).textContent = job.status + (job.cancel_requested && job.status === 'running' ? ' (cancelling)' : '');
  setProgress($('progress', row), job.progress);
  $('.pct', row).textContent = ` ${Math.round(job.progress * 100)} %`;
  const act = $('.act', row);
  const cancellable = (job.status === 'queued' || job.status === 'running') && !job.cancel_requested;
  const button = $('button.cancel', act);
  if (cancellable && !button) {
    act.append(el('button', { type: 'button', class: 'cancel small', text: 'Cancel', 'aria-label': `cancel ${job.kind} job ${job.id}`,
      onclick: () => cancelJob(job.id) }));
  } else if (!cancellable && button) {
    button.remove();
  }
  row.classList.toggle('selected', job.id === jobView.id);
}

async function cancelJob(id) {
  try {
    await api(`/v1/jobs/${encodeURIComponent(id)}`, { method: 'DELETE' });
    await refreshJobs();
  } catch (e) {
    $('#jobs-note').textContent = `Cancel failed: ${e.message}`;
  }
}

async function refreshJobs() {
  const { data } = await api('/v1/jobs?limit=50');
  const tbody = $('#jobs-table tbody');
  const rows = new Map($$('tr.job-row', tbody).map((r) => [r.dataset.jobId, r]));
  const order = data.jobs.map((job) => {
    const row = rows.get(job.id) || jobRow(job);
    updateJobRow(row, job);
    rows.delete(job.id);
    return row;
  });
  for (const stale of rows.values()) stale.remove();
  const current = Array.from(tbody.children);
  if (current.length !== order.length || current.some((r, i) => r !== order[i])) tbody.replaceChildren(...order);
  $('#jobs-note').textContent = data.jobs.length ? '' : '(no jobs yet)';
}

/** Polls the job list every second while the Jobs tab is visible (one chain at a time). */
function jobsPolling(on, delay = 0) {
  jobsOn = on;
  if (!on) { clearTimeout(jobsTimer); jobsTimer = null; }
  if (!on || jobsTimer || jobsInFlight) return;
  jobsTimer = setTimeout(async () => {
    jobsTimer = null;
    jobsInFlight = true;
    try {
      await refreshJobs();
    } catch (e) {
      $('#jobs-note').textContent = `Job list: ${e.message}`;
    } finally {
      jobsInFlight = false;
    }
    jobsPolling(jobsOn, 1000);
  }, delay);
}

/** The example documents of POST /v1/jobs, from the OpenAPI document. */
async function loadExamples() {
  if (examplesLoaded) return;
  examplesLoaded = true;
  try {
    const { data } = await api('/openapi.json');
    const examples = data.paths['/v1/jobs'].post.requestBody.content['application/json'].examples || {};
    const select = $('#job-example');
    for (const [name, ex] of Object.entries(examples)) {
      select.append(el('option', { value: name, text: ex.summary || name }));
    }
    select.addEventListener('change', () => {
      const ex = examples[select.value];
      if (ex) $('#job-doc').value = JSON.stringify(ex.value, null, 2);
    });
  } catch (e) {
    $('#job-example').disabled = true;
  }
}

/** Submits the JSON text of a textarea as a job; returns the job or null (the problem is shown in `box`). */
async function submitDocument(text, box, form) {
  clearProblem(box, form);
  try {
    JSON.parse(text);
  } catch (e) {
    showProblem(box, new Error(`The document is not JSON: ${e.message}`), form);
    return null;
  }
  try {
    const { data } = await api('/v1/jobs', { method: 'POST', body: text });
    return data.job;
  } catch (e) {
    showProblem(box, e, form);
    return null;
  }
}

function jobsInit() {
  $('#job-form').addEventListener('submit', async (ev) => {
    ev.preventDefault();
    const button = $('#job-submit');
    button.disabled = true;
    const job = await submitDocument($('#job-doc').value, $('#job-errors'), $('#job-form'));
    button.disabled = false;
    if (job) {
      location.hash = `#jobs/${job.id}`;
      refreshJobs().catch(() => {});
    }
  });
}
