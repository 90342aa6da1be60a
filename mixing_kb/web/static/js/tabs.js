// Tabs as the WAI-ARIA tabs pattern: one tab stop (roving tabindex), arrows, Home and End move and select.

export class Tabs {
  constructor(tablist, { onSelect } = {}) {
    this.tablist = tablist;
    this.onSelect = onSelect || (() => {});
    this.tabs = [...tablist.querySelectorAll('[role=tab]')];
    for (const tab of this.tabs) {
      tab.tabIndex = tab.getAttribute('aria-selected') === 'true' ? 0 : -1;
      tab.addEventListener('click', () => this.select(tab.dataset.tab));
      tab.addEventListener('keydown', (e) => this.key(e, tab));
    }
  }

  get selected() {
    const tab = this.tabs.find((t) => t.getAttribute('aria-selected') === 'true');
    return tab ? tab.dataset.tab : null;
  }

  select(name, { focus = false } = {}) {
    for (const tab of this.tabs) {
      const on = tab.dataset.tab === name;
      tab.setAttribute('aria-selected', on ? 'true' : 'false');
      tab.tabIndex = on ? 0 : -1;
      const panel = document.getElementById(tab.getAttribute('aria-controls'));
      if (panel) panel.hidden = !on;
      if (on && focus) tab.focus();
    }
    this.onSelect(name);
  }

  key(e, tab) {
    const i = this.tabs.indexOf(tab);
    const n = this.tabs.length;
    const to = { ArrowRight: (i + 1) % n, ArrowLeft: (i - 1 + n) % n, Home: 0, End: n - 1 }[e.key];
    if (to === undefined) return;
    e.preventDefault();
    this.select(this.tabs[to].dataset.tab, { focus: true });
  }
}
