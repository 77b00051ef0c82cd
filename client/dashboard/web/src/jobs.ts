// The jobs page: every job of evod, live, filtered by state and label; submit from a preset or a job file;
// pick jobs to compare.
import { ApiError, follow, get, post, stateName, toJob, type Job, type Json } from './api';
import { el, fitness } from './format';

const states = ['queued', 'running', 'paused', 'succeeded', 'failed', 'cancelled'];

function labelsText(job: Job) {
  return Object.entries(job.spec.labels ?? {})
    .map(([k, v]) => `${k}=${v}`)
    .join(' ');
}

function progress(job: Job) {
  const done = Math.max(0, job.generation + 1);
  const bar = el('div', 'progress');
  const fill = el('div', 'progress-fill');
  fill.style.width = `${Math.min(100, (100 * done) / Math.max(1, job.generations_budget))}%`;
  bar.append(fill);
  return el('td', '', bar, el('span', 'progress-text', `${done} / ${job.generations_budget}`));
}

export function jobsPage(root: HTMLElement): () => void {
  const stateFilter = el('select', 'filter-state');
  stateFilter.add(new Option('every state', ''));
  for (const s of states) stateFilter.add(new Option(s, s));
  const labelFilter = el('input', 'filter-label');
  labelFilter.placeholder = 'label key=value';
  const status = el('span', 'status');
  const body = el('tbody');
  const table = el('table', 'jobs');
  table.append(
    el('thead', '', el('tr', '', ...['', 'job', 'name', 'task', 'state', 'progress', 'best', 'gen/s', 'labels'].map((h) => el('th', '', h)))),
    body,
  );
  const compare = el('button', 'compare', 'compare the selected jobs');
  const selected = new Set<string>();
  compare.onclick = () => {
    if (selected.size > 0) location.hash = `#/compare/${[...selected].join(',')}`;
  };

  // submit
  const preset = el('select', 'submit-preset');
  const submit = el('button', 'submit', 'submit');
  const file = el('input', 'submit-file');
  file.type = 'file';
  file.accept = '.json,application/json';
  const submitStatus = el('span', 'status');
  get<{ name: string }[]>('/api/presets').then((presets) => presets.forEach((p) => preset.add(new Option(p.name, p.name))));
  const send = async (body: Json) => {
    try {
      const job = toJob(await post<Json>('/api/jobs', body));
      submitStatus.textContent = `submitted ${job.id}`;
      location.hash = `#/job/${job.id}`;
    } catch (e) {
      submitStatus.textContent = e instanceof ApiError ? `${e.code}: ${e.message}` : String(e);
    }
  };
  submit.onclick = () => send({ preset: preset.value });
  file.onchange = async () => {
    const f = file.files?.[0];
    if (!f) return;
    let job: unknown;
    try {
      job = JSON.parse(await f.text());
    } catch (e) {
      submitStatus.textContent = `${f.name}: not JSON: ${e}`;
      return;
    }
    send({ job: job as Json });
  };

  root.replaceChildren(
    el('h1', '', 'Jobs'),
    el('div', 'toolbar', 'Show ', stateFilter, ' ', labelFilter, ' ', compare, ' ', status),
    table,
    el('h2', '', 'Submit a job'),
    el('div', 'toolbar', 'preset ', preset, ' ', submit, ' or a job file ', file, ' ', submitStatus),
  );

  let jobs: Job[] = [];
  const render = () => {
    const wanted = stateFilter.value;
    const text = labelFilter.value.trim();
    const at = text.indexOf('=');
    const key = at < 0 ? text : text.slice(0, at).trim();
    const value = at < 0 ? undefined : text.slice(at + 1).trim();
    const labelled = (j: Job) => {
      const labels = j.spec.labels ?? {};
      return !key || (value === undefined ? key in labels : labels[key] === value);
    };
    const shown = jobs.filter((j) => (!wanted || stateName(j.state) === wanted) && labelled(j));
    body.replaceChildren(
      ...shown.map((j) => {
        const pick = el('input');
        pick.type = 'checkbox';
        pick.checked = selected.has(j.id);
        pick.onchange = () => (pick.checked ? selected.add(j.id) : selected.delete(j.id));
        const link = el('a', '', j.id);
        link.href = `#/job/${j.id}`;
        const rate = j.running_seconds > 0 ? ((j.generation + 1) / j.running_seconds).toFixed(2) : '—';
        const row = el(
          'tr',
          `job-row state-${stateName(j.state)}`,
          el('td', '', pick),
          el('td', '', link),
          el('td', '', j.spec.name ?? ''),
          el('td', '', String(j.spec.task ?? '')),
          el('td', 'state', stateName(j.state)),
          progress(j),
          el('td', 'best', fitness(j.best_fitness)),
          el('td', '', rate),
          el('td', '', labelsText(j)),
        );
        row.dataset.id = j.id;
        return row;
      }),
    );
    status.textContent = `${shown.length} of ${jobs.length} jobs`;
  };
  stateFilter.onchange = render;
  labelFilter.oninput = render;
  return follow('/api/jobs/events', {
    jobs: (data) => {
      jobs = ((data.jobs as Json[] | undefined) ?? []).map(toJob);
      render();
    },
    failure: (data) => {
      status.textContent = `evod does not answer: ${data.code}: ${data.message}`;
    },
  });
}
