// The class hierarchy tree beside the graph: lazy children by page, only the rows in view in the DOM,
// the ARIA tree pattern with a roving tabindex; and the breadcrumbs of the focused class.
import { api, enc } from './api.js';
import { h } from './dom.js';

const ROW_H = 26; // px: every row has this height, so the rows in view follow from scrollTop
const PAGE = 200;
const FIND_PAGE = 1000; // the pages read when looking for one class among many siblings
const OVERSCAN = 8;

export class ClassTree {
  constructor(el, { ontology, onSelect } = {}) {
    this.el = el; // the role=tree element; it scrolls
    this.onSelect = onSelect || (() => {});
    this.ontology = ontology || null;
    this.rowsEl = h('div', { class: 'tree-rows', role: 'none' });
    el.replaceChildren(this.rowsEl);
    el.setAttribute('role', 'tree');
    el.dataset.testid = 'class-tree';
    this.flat = [];
    this.activeKey = null;
    this.selectedKey = null;
    this.selectedIri = null;
    this.seq = 0;
    this.frame = 0;
    el.addEventListener('scroll', () => this.schedule());
    el.addEventListener('keydown', (e) => this.key(e));
    el.addEventListener('click', (e) => this.click(e));
    el.addEventListener('pointerover', (e) => this.hint(e));
    if (typeof ResizeObserver !== 'undefined') new ResizeObserver(() => this.schedule()).observe(el);
  }

  // ---------------------------------------------------------------- data

  async load(ontologyId) {
    this.ontology = ontologyId;
    const seq = ++this.seq;
    this.root = { key: '', iri: null, level: 0, expanded: true, kids: null, total: 0, pages: new Set(), parent: null };
    this.activeKey = this.selectedKey = this.selectedIri = null;
    this.flat = [];
    this.el.dataset.state = 'loading';
    this.el.scrollTop = 0;
    this.render();
    await this.page(this.root, 0, PAGE);
    if (seq !== this.seq) return;
    this.el.dataset.state = 'ready';
    this.rebuild();
  }

  url(node, offset, limit) {
    const parent = node.iri ? `&parent=${enc(node.iri)}` : '';
    return `/api/ontologies/${enc(this.ontology)}/tree?offset=${offset}&limit=${limit}${parent}`;
  }

  // Reads one page of a node's children into its slots; the same page is read once.
  async page(node, offset, limit) {
    const at = Math.floor(offset / limit);
    const tag = `${limit}:${at}`;
    if (node.pages.has(tag)) return node.pending && node.pending.get(tag);
    node.pages.add(tag);
    node.pending = node.pending || new Map();
    const seq = this.seq;
    const promise = api.get(this.url(node, at * limit, limit)).then((data) => {
      if (seq !== this.seq) return;
      if (!node.kids) node.kids = new Array(data.total);
      node.total = data.total;
      data.items.forEach((item, i) => {
        const slot = data.offset + i;
        if (!node.kids[slot]) node.kids[slot] = this.child(node, item, slot);
      });
    }).catch((err) => { node.pages.delete(tag); node.error = err.message; });
    node.pending.set(tag, promise);
    return promise;
  }

  child(parent, item, index) {
    return { key: `${parent.key}\u0001${item.iri}`, iri: item.iri, item, index, level: parent.level + 1, parent,
      expanded: false, kids: null, total: item.children, pages: new Set() };
  }

  // The rows shown, in order: each expanded node's children (read or still to read) under it.
  rebuild() {
    const flat = [];
    const walk = (node) => {
      const n = node.kids ? node.kids.length : 0;
      for (let i = 0; i < n; i++) {
        const kid = node.kids[i];
        flat.push(kid || { placeholder: true, parent: node, index: i, level: node.level + 1, key: `${node.key}\u0002${i}` });
        if (kid && kid.expanded) walk(kid);
      }
    };
    if (this.root) walk(this.root);
    this.flat = flat;
    this.positions = new Map(flat.map((row, i) => [row.key, i]));
    if (this.activeKey === null || !this.positions.has(this.activeKey)) this.activeKey = flat.length ? flat[0].key : null;
    this.render();
  }

  async expand(node) {
    if (!node || node.placeholder || !node.total || node.expanded) return;
    node.expanded = true;
    if (!node.kids) {
      node.loading = true;
      this.rebuild();
      node.ready = this.page(node, 0, PAGE);
      await node.ready;
      node.loading = false;
    }
    this.rebuild();
  }

  firstChild(row) {
    const at = this.positions.get(row.key);
    const next = this.flat[at + 1];
    if (next && next.parent === row) this.move(next.key);
  }

  collapse(node) {
    if (!node || !node.expanded) return;
    node.expanded = false;
    if (this.activeKey && this.activeKey.startsWith(`${node.key}\u0001`)) this.activeKey = node.key;
    this.rebuild();
  }

  // Finds the child with that IRI among a node's children, reading pages until it is there.
  async find(node, iri) {
    const seen = () => (node.kids || []).find((k) => k && k.iri === iri);
    if (!node.kids) await this.page(node, 0, FIND_PAGE);
    let offset = 0;
    while (!seen() && node.kids && offset < node.kids.length) {
      await this.page(node, offset, FIND_PAGE);
      offset += FIND_PAGE;
    }
    return seen() || null;
  }

  // Opens the tree along the first path from the top down to the class, shows its row and selects it.
  async reveal(iri) {
    const seq = this.seq;
    this.selectedIri = iri;
    let paths;
    try {
      paths = await api.get(`/api/ontologies/${enc(this.ontology)}/tree/paths?iri=${enc(iri)}`);
    } catch (err) {
      this.render();
      return false; // an expression or an individual: not in the tree
    }
    if (seq !== this.seq || !paths.paths.length) return false;
    let node = this.root;
    for (const step of paths.paths[0]) {
      const kid = await this.find(node, step.id);
      if (seq !== this.seq || !kid) return false;
      if (step.id !== iri) kid.expanded = true;
      node = kid;
    }
    this.selectedKey = this.activeKey = node.key;
    this.rebuild();
    this.scrollTo(node.key, 'center');
    this.el.dataset.revealed = iri;
    return true;
  }

  // Marks the class as selected where its row is (after the tree itself chose it).
  mark(key, iri) {
    this.selectedKey = key;
    this.selectedIri = iri;
    this.render();
  }

  clear() {
    this.selectedKey = this.selectedIri = null;
    delete this.el.dataset.revealed;
    this.render();
  }

  // ---------------------------------------------------------------- drawing

  schedule() {
    if (this.frame) return;
    this.frame = requestAnimationFrame(() => { this.frame = 0; this.render(); });
  }

  render() {
    const flat = this.flat;
    this.rowsEl.style.height = `${flat.length * ROW_H}px`;
    const height = this.el.clientHeight || 400;
    const first = Math.max(0, Math.floor(this.el.scrollTop / ROW_H) - OVERSCAN);
    const last = Math.min(flat.length, Math.ceil((this.el.scrollTop + height) / ROW_H) + OVERSCAN);
    const shown = [];
    for (let i = first; i < last; i++) shown.push(i);
    const active = this.activeKey !== null ? this.positions.get(this.activeKey) : undefined;
    // the row that holds the tab stop stays in the DOM, scrolled away or not
    if (active !== undefined && (active < first || active >= last)) shown.push(active);
    const hadFocus = this.el.contains(document.activeElement);
    const missing = new Map();
    this.rowsEl.replaceChildren(...shown.map((i) => {
      const row = flat[i];
      if (row.placeholder) {
        const list = missing.get(row.parent) || [];
        list.push(row.index);
        missing.set(row.parent, list);
      }
      return this.row(row, i);
    }));
    if (hadFocus && active !== undefined) {
      const el = this.rowsEl.querySelector('[tabindex="0"]');
      if (el && document.activeElement !== el) el.focus({ preventScroll: true });
    }
    for (const [node, indices] of missing) this.fill(node, indices);
  }

  async fill(node, indices) {
    const pages = new Set(indices.map((i) => Math.floor(i / PAGE)));
    await Promise.all([...pages].map((p) => this.page(node, p * PAGE, PAGE)));
    this.rebuild();
  }

  row(row, i) {
    const siblings = row.parent ? row.parent.kids.length : 0;
    const index = row.index;
    const attrs = {
      role: 'treeitem', id: `tree-row-${i}`, 'data-key': row.key, 'aria-level': row.level,
      'aria-setsize': siblings, 'aria-posinset': index + 1, tabindex: row.key === this.activeKey ? '0' : '-1',
      class: 'tree-row', style: `top:${i * ROW_H}px;padding-left:${(row.level - 1) * 14 + 4}px`,
    };
    if (row.placeholder) {
      return h('div', { ...attrs, 'aria-busy': 'true', class: 'tree-row placeholder' }, h('span', { class: 'tree-label' }, 'Loading…'));
    }
    const item = row.item;
    attrs['data-testid'] = 'tree-item';
    attrs['data-iri'] = row.iri;
    attrs['aria-selected'] = row.key === this.selectedKey ? 'true' : 'false';
    if (row.iri === this.selectedIri) attrs.class += ' same-class';
    if (item.children) attrs['aria-expanded'] = row.expanded ? 'true' : 'false';
    const others = item.parents - 1;
    return h('div', attrs,
      h('span', { class: 'tree-toggle', 'aria-hidden': 'true' }),
      h('span', { class: 'tree-label', title: item.iri }, item.label),
      others > 0 ? h('span', { class: 'tree-multi', 'data-testid': 'tree-multi', 'aria-hidden': 'true',
        title: row.others ? `also under ${row.others.join(', ')}` : `also under ${others} other ${others === 1 ? 'class' : 'classes'}` }) : null,
      item.descendants ? h('span', { class: 'tree-count', title: `${item.descendants} subclasses in all` }, String(item.descendants)) : null,
      row.loading ? h('span', { class: 'tree-busy' }, '…') : null);
  }

  scrollTo(key, block = 'nearest') {
    const i = this.positions.get(key);
    if (i === undefined) return;
    const top = i * ROW_H;
    const height = this.el.clientHeight;
    if (block === 'center') this.el.scrollTop = Math.max(0, top - height / 2 + ROW_H / 2);
    else if (top < this.el.scrollTop) this.el.scrollTop = top;
    else if (top + ROW_H > this.el.scrollTop + height) this.el.scrollTop = top + ROW_H - height;
    this.render();
  }

  // The other parents' names, in the marker's title, once the pointer is on it.
  async hint(e) {
    const marker = e.target.closest && e.target.closest('.tree-multi');
    const rowEl = marker && marker.closest('[data-key]');
    const row = rowEl && this.flat[this.positions.get(rowEl.dataset.key)];
    if (!row || row.others || row.naming) return;
    row.naming = true;
    try {
      const data = await api.get(`/api/ontologies/${enc(this.ontology)}/tree/paths?iri=${enc(row.iri)}`);
      const names = [...new Set(data.paths.filter((p) => p.length > 1).map((p) => p[p.length - 2])
        .filter((p) => p.id !== (row.parent && row.parent.iri)).map((p) => p.label))];
      if (names.length) row.others = names;
      this.render();
    } catch (err) {
      // the count stays in the title
    } finally {
      row.naming = false;
    }
  }

  // ---------------------------------------------------------------- input

  rowOf(el) {
    const rowEl = el.closest && el.closest('[data-key]');
    return rowEl ? this.flat[this.positions.get(rowEl.dataset.key)] : null;
  }

  click(e) {
    const row = this.rowOf(e.target);
    if (!row || row.placeholder) return;
    this.activeKey = row.key;
    if (e.target.closest('.tree-toggle')) {
      if (row.expanded) this.collapse(row); else this.expand(row);
      return;
    }
    this.choose(row);
  }

  choose(row) {
    this.mark(row.key, row.iri);
    this.onSelect(row.iri);
  }

  move(key) {
    if (key === null || key === undefined) return;
    this.activeKey = key;
    this.scrollTo(key);
    const el = this.rowsEl.querySelector('[tabindex="0"]');
    if (el) el.focus({ preventScroll: true });
  }

  key(e) {
    const at = this.activeKey !== null ? this.positions.get(this.activeKey) : undefined;
    if (at === undefined) return;
    const row = this.flat[at];
    const keys = {
      ArrowDown: () => this.move(this.flat[Math.min(at + 1, this.flat.length - 1)].key),
      ArrowUp: () => this.move(this.flat[Math.max(at - 1, 0)].key),
      Home: () => this.move(this.flat[0].key),
      End: () => this.move(this.flat[this.flat.length - 1].key),
      ArrowRight: () => {
        if (row.placeholder || !row.item.children) return;
        if (!row.expanded) this.expand(row); // the row keeps the focus: render() gives it back
        else if (row.loading) row.ready.then(() => this.firstChild(row)); // a key pressed while they load
        else this.firstChild(row);
      },
      ArrowLeft: () => {
        if (!row.placeholder && row.expanded) { this.collapse(row); this.move(row.key); } else if (row.parent && row.parent.key) this.move(row.parent.key);
      },
      Enter: () => { if (!row.placeholder) this.choose(row); },
      ' ': () => { if (!row.placeholder) this.choose(row); },
    };
    const act = keys[e.key];
    if (!act) return;
    e.preventDefault();
    act();
  }
}

// The paths from the top of the hierarchy down to the focused class, each step a link that focuses it.
// One line, always there, so that the graph below keeps its size; further paths open below it.
export class Breadcrumbs {
  constructor(el, { onFocus, href } = {}) {
    this.el = el;
    this.onFocus = onFocus || (() => {});
    this.href = href || ((iri) => `?focus=${enc(iri)}`);
    this.seq = 0;
    this.clear();
  }

  clear() {
    this.seq++;
    this.el.replaceChildren(h('p', { class: 'crumbs-hint' }, 'Choose a class in the tree, the graph or the search.'));
    delete this.el.dataset.iri;
  }

  list(path) {
    return h('ol', { class: 'crumbs' }, path.map((step, i) => h('li', {},
      i === path.length - 1
        ? h('span', { 'aria-current': 'location' }, step.label)
        : h('a', { href: this.href(step.id), 'data-iri': step.id, onclick: (e) => { e.preventDefault(); this.onFocus(step.id); } }, step.label))));
  }

  async show(ontology, iri) {
    const seq = ++this.seq;
    let data;
    try {
      data = await api.get(`/api/ontologies/${enc(ontology)}/tree/paths?iri=${enc(iri)}`);
    } catch (err) {
      data = null; // not a class: no path to show
    }
    if (seq !== this.seq) return;
    if (!data || !data.paths.length) { this.clear(); return; }
    const [first, ...others] = data.paths;
    const parts = [this.list(first)];
    if (others.length) {
      const more = h('div', { class: 'crumbs-others', id: 'crumbs-others', hidden: true }, others.map((p) => this.list(p)),
        data.truncated ? h('p', { class: 'crumbs-hint' }, 'and more paths') : null);
      const count = `${others.length}${data.truncated ? '+' : ''}`;
      const button = h('button', { type: 'button', class: 'crumbs-more', 'aria-expanded': 'false', 'aria-controls': 'crumbs-others',
        'data-testid': 'breadcrumbs-more',
        onclick: () => { more.hidden = !more.hidden; button.setAttribute('aria-expanded', more.hidden ? 'false' : 'true'); },
      }, `+${count} ${others.length === 1 && !data.truncated ? 'path' : 'paths'}`);
      parts.push(button, more);
    }
    this.el.replaceChildren(...parts);
    this.el.dataset.iri = iri;
  }
}
