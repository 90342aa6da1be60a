// The graph's legend: one row per group of what is drawn, named by its label, with counts; it folds.

export class Legend {
  constructor(el, { onPick } = {}) {
    this.el = el;
    this.onPick = onPick || (() => {});
    this.open = !(window.matchMedia && window.matchMedia('(max-width: 800px)').matches);
    this.toggle = document.createElement('button');
    this.toggle.type = 'button';
    this.toggle.className = 'legend-toggle';
    this.toggle.dataset.testid = 'legend-toggle';
    this.toggle.setAttribute('aria-controls', 'legend-rows');
    this.toggle.addEventListener('click', () => this.setOpen(!this.open));
    this.list = document.createElement('ul');
    this.list.id = 'legend-rows';
    this.list.className = 'legend-rows';
    this.list.setAttribute('aria-label', 'Groups in the view');
    this.rows = [];
  }

  setOpen(open) {
    this.open = open;
    this.toggle.setAttribute('aria-expanded', open ? 'true' : 'false');
    this.list.hidden = !open;
    this.el.classList.toggle('folded', !open);
  }

  /** rows: [{group, label, colour, count, title}] of what the view shows. */
  render(rows) {
    this.rows = rows;
    const total = rows.reduce((sum, r) => sum + r.count, 0);
    this.toggle.textContent = `Legend · ${rows.length} group${rows.length === 1 ? '' : 's'}`;
    this.list.replaceChildren(...rows.map((r) => {
      const li = document.createElement('li');
      li.dataset.group = r.group;
      const button = document.createElement('button');
      button.type = 'button';
      button.title = r.title || r.label;
      const sw = document.createElement('span');
      sw.className = 'swatch';
      sw.style.background = r.colour;
      sw.setAttribute('aria-hidden', 'true');
      const count = document.createElement('span');
      count.className = 'count';
      count.textContent = String(r.count);
      button.append(sw, document.createTextNode(r.label), count);
      button.addEventListener('click', () => this.onPick(r.group));
      li.append(button);
      return li;
    }));
    this.el.replaceChildren(this.toggle, this.list);
    this.el.dataset.total = String(total);
    this.setOpen(this.open);
  }
}
