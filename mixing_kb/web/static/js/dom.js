// Small DOM helpers: element builder, escaping, the visible error box and the progress bar.

export function h(tag, attrs = {}, ...children) {
  const el = document.createElement(tag);
  for (const [key, value] of Object.entries(attrs || {})) {
    if (value === undefined || value === null || value === false) continue;
    if (key === 'class') el.className = value;
    else if (key === 'dataset') Object.assign(el.dataset, value);
    else if (key.startsWith('on')) el.addEventListener(key.slice(2), value);
    else if (value === true) el.setAttribute(key, '');
    else el.setAttribute(key, value);
  }
  for (const child of children.flat()) {
    if (child === null || child === undefined || child === false) continue;
    el.append(child instanceof Node ? child : document.createTextNode(String(child)));
  }
  return el;
}

const errorBox = () => document.getElementById('error');

export function showError(title, err) {
  const box = errorBox();
  box.replaceChildren(h('strong', {}, title), err && err.message ? err.message : String(err || ''));
  if (err && err.details && Array.isArray(err.details.tried)) {
    box.append(h('div', {}, `Formats tried: ${err.details.tried.join(', ')}`));
  }
  box.hidden = false;
}

export function clearError() {
  const box = errorBox();
  box.hidden = true;
  box.replaceChildren();
}

export function progress(fraction, text) {
  const bar = document.getElementById('progress');
  if (fraction === null) { bar.hidden = true; return; }
  bar.hidden = false;
  bar.querySelector('.progress-bar').style.width = `${Math.round(Math.max(0, Math.min(1, fraction)) * 100)}%`;
  bar.querySelector('.progress-text').textContent = text || '';
}
