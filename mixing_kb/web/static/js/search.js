// The search bar: classes, properties and individuals suggested as you type, each with its kind; arrow keys
// highlight, Enter picks the highlighted hit or, with none, the first.
import { api, enc } from './api.js';
import { h } from './dom.js';

export class SearchBox {
  constructor({ input, button, list, onFocus, ontology }) {
    this.input = input;
    this.button = button;
    this.list = list;
    this.onFocus = onFocus;
    this.ontology = ontology; // () => current ontology id
    this.hits = [];
    this.active = -1;
    this.seq = 0;
    let timer = null;
    input.addEventListener('input', () => {
      clearTimeout(timer);
      timer = setTimeout(() => this.suggest(), 120);
    });
    input.addEventListener('keydown', (e) => this.key(e));
    input.addEventListener('blur', () => setTimeout(() => this.close(), 150));
    button.addEventListener('click', () => this.choose(this.active >= 0 ? this.active : 0, true));
    input.placeholder = 'Search classes, properties, individuals…';
  }

  async suggest() {
    const q = this.input.value.trim();
    const seq = ++this.seq;
    if (!q) { this.close(); return; }
    try {
      const data = await api.get(`/api/ontologies/${enc(this.ontology())}/search?q=${enc(q)}&limit=12`);
      if (seq !== this.seq) return; // a newer keystroke won
      this.hits = data.hits;
      this.render();
    } catch (err) {
      this.close();
    }
  }

  render() {
    this.active = -1; // nothing is highlighted until the arrow keys move: ArrowDown then Enter picks the first
    this.input.removeAttribute('aria-activedescendant');
    this.list.replaceChildren(...this.hits.map((hit, i) => h('li', {
      role: 'option', id: `suggestion-${i}`, 'data-id': hit.id, 'data-kind': hit.kind, 'aria-selected': 'false',
      onmousedown: (e) => { e.preventDefault(); this.choose(i, true); },
    }, h('span', { class: `kind kind-${hit.kind}`, 'data-testid': 'hit-kind' }, hit.kind),
    h('span', { class: 'hit-label' }, hit.label), h('small', {}, (hit.parents || []).map((p) => p.label).join(', ')))));
    if (!this.hits.length) this.list.append(h('li', { class: 'empty' }, 'Nothing matches.'));
    this.list.hidden = false;
    this.input.setAttribute('aria-expanded', 'true');
  }

  highlight(i) {
    this.active = i;
    [...this.list.children].forEach((li, k) => li.setAttribute('aria-selected', k === i ? 'true' : 'false'));
    const li = this.list.children[i];
    if (li && li.scrollIntoView) li.scrollIntoView({ block: 'nearest' });
    if (li) this.input.setAttribute('aria-activedescendant', li.id);
  }

  key(e) {
    if (e.key === 'ArrowDown' && this.hits.length) { e.preventDefault(); this.highlight((this.active + 1) % this.hits.length); }
    else if (e.key === 'ArrowUp' && this.hits.length) { e.preventDefault(); this.highlight(this.active <= 0 ? this.hits.length - 1 : this.active - 1); }
    else if (e.key === 'Enter') { e.preventDefault(); this.choose(this.active >= 0 ? this.active : 0, true); }
    else if (e.key === 'Escape') { this.close(); }
  }

  async choose(i, focus) {
    if (!this.hits.length && this.input.value.trim()) { await this.suggest(); }
    const hit = this.hits[i];
    if (!hit) return;
    this.input.value = hit.label;
    this.close();
    if (focus) this.onFocus(hit);
  }

  close() {
    this.list.hidden = true;
    this.input.setAttribute('aria-expanded', 'false');
  }
}
