// The simulation of the current inference: start it, show its progress, then its metrics,
// snapshot and trajectory plot.
import { api } from './api.js';
import { h } from './dom.js';

const fmt = (x, digits = 3) => (typeof x === 'number' ? Number(x.toFixed(digits)).toString() : String(x));

export class SimulationPanel {
  constructor(root) {
    this.root = root;
    this.request = null;
    this.timer = null;
    this.button = h('button', { type: 'button', 'data-testid': 'sim-start', disabled: true }, 'Simulate this plan');
    this.force = h('input', { type: 'checkbox', 'data-testid': 'sim-force' });
    this.progress = h('progress', { 'data-testid': 'sim-progress', max: '1', value: '0', hidden: true });
    this.phase = h('span', { class: 'hint', 'data-testid': 'sim-phase' });
    this.result = h('div', { 'data-testid': 'sim-result' });
    this.button.addEventListener('click', () => this.start());
    root.replaceChildren(
      h('h3', {}, 'Simulation'),
      h('div', { class: 'row' }, this.button, h('label', { class: 'inline' }, this.force, ' run even if the tool does not fit')),
      h('div', { class: 'row' }, this.progress, this.phase),
      this.result,
    );
  }

  // Called with each inference: only a plan with a tool and a container can be simulated.
  setPlan(request, answer) {
    this.request = answer && answer.tool && answer.container ? request : null;
    this.button.disabled = !this.request;
    this.button.title = this.request ? '' : 'Choose a tool and a container, then infer, to simulate the plan.';
    this.answer = answer;
  }

  async start() {
    if (!this.request) return;
    clearTimeout(this.timer);
    this.button.disabled = true;
    this.result.replaceChildren();
    this.progress.hidden = false;
    this.progress.value = 0;
    this.phase.textContent = 'Queued…';
    const body = { ...this.request };
    delete body.reasoner;
    if (this.force.checked) body.settings = { force: true };
    try {
      const job = await api.post('/api/simulations', body);
      this.poll(job.status_url);
    } catch (err) {
      this.fail(err.message);
    }
  }

  async poll(url) {
    try {
      const job = await api.get(url);
      this.progress.value = job.progress || 0;
      this.phase.textContent = job.status === 'queued' ? 'Queued…' : `${job.phase || job.status} (${Math.round((job.progress || 0) * 100)}%)`;
      if (job.status === 'done') { this.done(job.result); return; }
      if (job.status === 'failed') { this.fail(job.error ? job.error.message : 'The simulation failed.'); return; }
      this.timer = setTimeout(() => this.poll(url), 300);
    } catch (err) {
      this.fail(err.message);
    }
  }

  fail(message) {
    this.progress.hidden = true;
    this.phase.textContent = '';
    this.button.disabled = !this.request;
    this.result.replaceChildren(h('div', { class: 'refusal', 'data-testid': 'sim-error' }, message));
  }

  done(result) {
    this.progress.value = 1;
    this.phase.textContent = 'Done.';
    this.button.disabled = !this.request;
    const m = result.metrics;
    this.result.replaceChildren(
      h('table', { 'data-testid': 'sim-metrics' },
        h('tr', {}, h('th', {}, 'Motions'), h('td', {}, result.motions.join(' → '))),
        h('tr', {}, h('th', {}, 'Tracking error'), h('td', {}, `${fmt(m.tracking_error_mm.mean, 2)} mm mean, ${fmt(m.tracking_error_mm.max, 2)} mm max`)),
        h('tr', {}, h('th', {}, 'Tool–container contacts'), h('td', { class: m.tool_container_contacts ? '' : 'ok' }, String(m.tool_container_contacts))),
        h('tr', {}, h('th', {}, 'Largest distance from the axis'), h('td', {}, `${fmt(m.max_radius_m, 4)} m`)),
        h('tr', {}, h('th', {}, 'Waypoints'), h('td', {}, String(m.waypoints))),
        h('tr', {}, h('th', {}, 'Time'), h('td', {}, `${fmt(m.sim_time_s, 1)} s simulated in ${fmt(m.wall_time_s, 1)} s`))),
      h('table', { 'data-testid': 'sim-phases' },
        h('tr', {}, h('th', {}, 'Phase'), h('th', {}, 'OK'), h('th', {}, 'Wall time')),
        result.phases.map((p) => h('tr', {}, h('td', {}, p.name), h('td', {}, p.ok ? 'yes' : 'NO'), h('td', {}, `${fmt(p.wall_time_s, 2)} s`)))),
      h('img', { src: result.snapshot_url, alt: 'Snapshot of the simulated robot mixing', class: 'sim-image', 'data-testid': 'sim-snapshot' }),
      h('img', { src: result.plot_url, alt: 'Planned and executed tool-tip paths, seen from above', class: 'sim-image', 'data-testid': 'sim-plot' }),
    );
  }
}
