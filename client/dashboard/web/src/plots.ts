// The job page's plots (uPlot): fitness with its standard-deviation band, time per generation by phase
// (stacked), evaluations and physics steps per second, falls; and the fitness of several jobs overlaid.
import uPlot from 'uplot';
import 'uplot/dist/uPlot.min.css';
import type { Report } from './api';

const colours = ['#2e7dd7', '#d7702e', '#3aa655', '#a63aa6', '#c9a400', '#17a2b8', '#e83e8c', '#6c757d'];

// A plot whose data grows: `set` replaces its columns and redraws.
export class Plot {
  readonly element: HTMLDivElement;
  private readonly plot: uPlot;

  constructor(title: string, series: uPlot.Series[], bands: uPlot.Band[] = [], yLabel = '') {
    this.element = document.createElement('div');
    this.element.className = 'plot';
    const opts: uPlot.Options = {
      title,
      width: 560,
      height: 240,
      series: [{ label: 'generation' }, ...series],
      bands,
      axes: [{ label: 'generation' }, { label: yLabel, size: 70 }],
      scales: { x: { time: false } },
      legend: { live: true },
    };
    this.plot = new uPlot(opts, [[], ...series.map(() => [])], this.element);
    new ResizeObserver(() => {
      const w = this.element.clientWidth;
      if (w > 0 && Math.abs(w - this.plot.width) > 2) this.plot.setSize({ width: w, height: 240 });
    }).observe(this.element);
  }

  // Replaces the columns (the generations first); the element's data-points says how many (tests read it).
  set(columns: (number | null)[][]) {
    this.plot.setData(columns as uPlot.AlignedData);
    this.element.dataset.points = String(columns[0]?.length ?? 0);
  }
}

const finite = (v: number) => (Number.isFinite(v) ? v : null);

// The plots of one job, fed its whole history each time it grows.
export class JobPlots {
  readonly element: HTMLDivElement;
  readonly fitness: Plot;
  private readonly phases: Plot;
  private readonly evaluations: Plot;
  private readonly steps: Plot;
  private readonly falls: Plot;

  constructor() {
    this.element = document.createElement('div');
    this.element.className = 'plots';
    this.fitness = new Plot(
      'Fitness of the parents per generation',
      [
        { label: 'best ever', stroke: colours[0], width: 2 },
        { label: 'max', stroke: colours[2] },
        { label: 'mean', stroke: colours[1] },
        { label: 'min', stroke: colours[5] },
        { label: 'mean + std', stroke: 'rgba(215,112,46,0.3)' },
        { label: 'mean - std', stroke: 'rgba(215,112,46,0.3)' },
      ],
      [{ series: [5, 6], fill: 'rgba(215,112,46,0.12)' }],
      'fitness',
    );
    // stacked: each series is the sum of those below it
    this.phases = new Plot(
      'Time per generation by phase (stacked)',
      [
        { label: 'ES', stroke: colours[0], fill: 'rgba(46,125,215,0.35)' },
        { label: '+ physics', stroke: colours[2], fill: 'rgba(58,166,85,0.35)' },
        { label: '+ rest of evaluation', stroke: colours[1], fill: 'rgba(215,112,46,0.35)' },
        // not stacked: the batched GPU controllers' device time, which overlaps other shards' physics
        { label: 'GPU controllers (overlaps physics)', stroke: colours[3], dash: [5, 4] },
      ],
      [
        { series: [2, 1], fill: 'rgba(58,166,85,0.35)' },
        { series: [3, 2], fill: 'rgba(215,112,46,0.35)' },
      ],
      's',
    );
    this.evaluations = new Plot('Evaluations per second', [{ label: 'evaluations/s', stroke: colours[0] }], [], '1/s');
    this.steps = new Plot('Physics steps per second', [{ label: 'steps/s', stroke: colours[3] }], [], '1/s');
    this.falls = new Plot('Episodes that fell', [{ label: 'falls', stroke: colours[6], width: 2 }], [], 'episodes');
    this.element.append(
      this.fitness.element,
      this.phases.element,
      this.evaluations.element,
      this.steps.element,
      this.falls.element,
    );
  }

  update(reports: Report[]) {
    const g = reports.map((r) => r.generation);
    this.fitness.set([
      g,
      reports.map((r) => finite(r.best_ever)),
      reports.map((r) => finite(r.max)),
      reports.map((r) => finite(r.mean)),
      reports.map((r) => finite(r.min)),
      reports.map((r) => finite(r.mean + r.std)),
      reports.map((r) => finite(r.mean - r.std)),
    ]);
    const es = reports.map((r) => r.es_seconds);
    const physics = reports.map((r, i) => es[i] + r.physics_seconds);
    const evaluation = reports.map((r) => r.es_seconds + r.evaluation_seconds);
    this.phases.set([g, es, physics, evaluation, reports.map((r) => r.controller_seconds)]);
    const dt = reports.map((r, i) => (i === 0 ? r.elapsed_seconds : r.elapsed_seconds - reports[i - 1].elapsed_seconds));
    const evals = reports.map((r, i) => r.evaluations - (i === 0 ? 0 : reports[i - 1].evaluations));
    this.evaluations.set([g, evals.map((e, i) => (dt[i] > 0 ? e / dt[i] : null))]);
    this.steps.set([g, reports.map((r, i) => (dt[i] > 0 && r.physics_steps > 0 ? r.physics_steps / dt[i] : null))]);
    this.falls.set([g, reports.map((r) => r.falls)]);
  }
}

// The best-ever and mean fitness of several jobs on one plot.
export function overlay(runs: { id: string; reports: Report[] }[]): HTMLDivElement {
  const generations = [...new Set(runs.flatMap((r) => r.reports.map((x) => x.generation)))].sort((a, b) => a - b);
  const series: uPlot.Series[] = [];
  const columns: (number | null)[][] = [generations];
  runs.forEach((run, i) => {
    const byGeneration = new Map(run.reports.map((r) => [r.generation, r]));
    series.push({ label: `${run.id} best ever`, stroke: colours[i % colours.length], width: 2 });
    series.push({ label: `${run.id} mean`, stroke: colours[i % colours.length], dash: [4, 4] });
    columns.push(generations.map((g) => finite(byGeneration.get(g)?.best_ever ?? NaN)));
    columns.push(generations.map((g) => finite(byGeneration.get(g)?.mean ?? NaN)));
  });
  const plot = new Plot('Fitness per generation', series, [], 'fitness');
  plot.set(columns);
  return plot.element;
}
