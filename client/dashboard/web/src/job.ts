// One job's page: its record and actions, its plots growing live, its spec, and its champion walking.
import { ApiError, follow, isFinal, jobAction, stateName, toJob, toReport, type Job, type Json, type Report } from './api';
import { duration, el, fitness, rate } from './format';
import { JobPlots } from './plots';
import { championView } from './champion';

export function jobPage(root: HTMLElement, id: string): () => void {
  const title = el('h1', '', id);
  const state = el('span', 'state-badge');
  const message = el('span', 'message');
  const facts = el('dl', 'facts');
  const actions = el('div', 'toolbar');
  const actionStatus = el('span', 'status');
  const buttons = (['pause', 'resume', 'cancel'] as const).map((a) => {
    const b = el('button', `action-${a}`, a);
    b.onclick = async () => {
      try {
        // the record it answers may be older than one the event stream brought meanwhile (a pause
        // that took effect at once): the stream, in order, is what the page shows
        await jobAction(id, a);
        actionStatus.textContent = '';
      } catch (e) {
        actionStatus.textContent = e instanceof ApiError ? `${e.code}: ${e.message}` : String(e);
      }
    };
    return b;
  });
  const download = el('a', 'download', 'download the champion');
  download.href = `/api/jobs/${id}/champion`;
  actions.append(...buttons, ' ', download, ' ', actionStatus);
  const plots = new JobPlots();
  const spec = el('pre', 'spec');
  const champion = el('div', 'champion');
  const showChampion = el('button', 'show-champion', 'replay the champion in 3D');
  champion.append(showChampion);
  root.replaceChildren(
    el('p', '', Object.assign(el('a', '', '← jobs'), { href: '#/' })),
    title,
    el('div', 'toolbar', state, ' ', message),
    actions,
    facts,
    plots.element,
    el('h2', '', 'Champion'),
    champion,
    el('details', '', el('summary', '', 'Spec'), spec),
  );

  let job: Job | undefined;
  const reports: Report[] = [];
  let championShown = false;
  const fact = (name: string, value: string) => [el('dt', '', name), el('dd', '', value)];
  const show = (j: Job) => {
    job = j;
    title.textContent = `${j.id}${j.spec.name ? ` — ${j.spec.name}` : ''}`;
    const s = stateName(j.state);
    state.textContent = s;
    state.className = `state-badge state-${s}`;
    message.textContent = j.message;
    buttons[0].disabled = s !== 'running' && s !== 'queued';
    buttons[1].disabled = s !== 'paused';
    buttons[2].disabled = isFinal(j.state);
    spec.textContent = JSON.stringify(j.spec, null, 2);
    refresh();
    if (isFinal(j.state) && !championShown && Number.isFinite(j.best_fitness) && j.spec.task !== undefined) loadChampion();
  };
  const refresh = () => {
    if (!job) return;
    const last = reports[reports.length - 1];
    const steps = reports.reduce((n, r) => n + r.physics_steps, 0);
    const seconds = last?.elapsed_seconds ?? job.running_seconds;
    facts.replaceChildren(
      ...fact('generation', `${job.generation + 1} of ${job.generations_budget}`),
      ...fact('best fitness', `${fitness(job.best_fitness)} (bred in generation ${job.best_generation})`),
      ...fact('evaluations', `${job.evaluations} (${rate(job.evaluations / Math.max(job.running_seconds, 1e-9), 'evaluations')})`),
      ...(steps > 0 ? fact('physics steps', `${steps} (${rate(steps / Math.max(seconds, 1e-9), 'steps')})`) : []),
      ...fact('running time', duration(job.running_seconds)),
      ...fact('backend', `${job.backend || '—'} ${job.device ? `(${job.device})` : ''}`),
      ...(job.controllers ? fact('controllers', job.controllers) : []),
    );
  };

  let drawPending = false;
  const draw = () => {
    if (drawPending) return;
    drawPending = true;
    requestAnimationFrame(() => {
      drawPending = false;
      plots.update(reports);
      refresh();
    });
  };

  const loadChampion = async () => {
    championShown = true;
    showChampion.disabled = true;
    showChampion.textContent = 'replaying the champion…';
    try {
      champion.replaceChildren(await championView(`/api/jobs/${id}/replay`));
    } catch (e) {
      championShown = false;
      showChampion.disabled = false;
      showChampion.textContent = 'replay the champion in 3D';
      champion.replaceChildren(showChampion, el('span', 'status', e instanceof ApiError ? `${e.code}: ${e.message}` : String(e)));
    }
  };
  showChampion.onclick = loadChampion;

  let stop: () => void = () => {};
  let left = false;
  const start = () => {
    reports.length = 0;
    stop = follow(
      `/api/jobs/${id}/events`,
      {
        job: (data: Json) => show(toJob(data)),
        report: (data: Json) => {
          reports.push(toReport(data));
          draw();
        },
        failure: (data: Json) => {
          message.textContent = `${data.code}: ${data.message}`;
          if (data.code !== 'NOT_FOUND') setTimeout(() => left || start(), 5000);
        },
      },
      ['end', 'failure'],
    );
  };
  start();
  return () => {
    left = true;
    stop();
  };
}
