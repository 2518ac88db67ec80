"""The one page of ``dl serve``: HTML, style and script inline (no CDN, no request but to this
server).  The script only shows what the server answered; it decides nothing."""
from __future__ import annotations

import json


def page_html(token: str) -> str:
    # a <script> element's text is not HTML-decoded: only "</script" must not appear in it
    config = json.dumps({"token": token}).replace("<", "\\u003c")
    return PAGE.replace("__CONFIG__", config)


PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>dl serve</title>
<style>
  body { font: 15px/1.4 system-ui, sans-serif; margin: 0; color: #222; }
  header { padding: .5em 1em; background: #f3f3f3; border-bottom: 1px solid #ddd;
           display: flex; gap: 1em; align-items: center; flex-wrap: wrap; }
  header h1 { font-size: 1.1em; margin: 0; }
  main { display: flex; gap: 1em; padding: 1em; align-items: flex-start; }
  #left { flex: 1 1 50%; min-width: 0; }
  #right { flex: 1 1 50%; min-width: 0; }
  textarea { width: 100%; box-sizing: border-box; height: 70vh; font: 13px/1.35 monospace;
             white-space: pre; overflow: auto; tab-size: 2; }
  button { font: inherit; padding: .25em .9em; }
  .how { color: #555; font-size: .9em; margin: .3em 0; }
  .badge { display: inline-block; padding: 0 .5em; border-radius: 3px; color: #fff;
           font-weight: 600; font-size: .85em; }
  .badge.proved { background: #1a7f37; }
  .badge.open, .badge.refuted, .badge.error { background: #c62828; }
  .badge.checking { background: #777; }
  #errors li { color: #c62828; cursor: pointer; font-family: monospace; }
  #formulas label { display: block; font: 600 13px monospace; margin-top: .5em; }
  #formulas textarea { height: 5em; white-space: pre-wrap; }
  .entry { border: 1px solid #ddd; border-radius: 4px; padding: .5em; margin-bottom: 1em; }
  .entry > .message { white-space: pre-wrap; overflow-wrap: anywhere; font-size: .9em; }
  ul.tree { list-style: none; padding-left: 1em; margin: 0; }
  ul.tree li { margin: .15em 0; overflow-wrap: anywhere; }
  .reason { color: #555; font-size: .85em; overflow-wrap: anywhere; }
  .changed { outline: 2px solid #f9a825; }
  .was { color: #8a6d00; font-size: .8em; }
  .cex { display: flex; flex-wrap: wrap; gap: .2em .8em; font: 12px monospace; margin: .2em 0;
         padding: .2em .4em; background: #fff4f4; border: 1px solid #f3caca; }
  summary { cursor: pointer; }
  #stepper .goal { border: 1px solid #bbb; border-radius: 4px; padding: .4em; margin: .5em 0; }
  #stepper .fml { font: 13px monospace; cursor: pointer; padding: 0 .2em; overflow-wrap: anywhere; }
  #stepper .fml:hover, #stepper .fml.picked { background: #e3f2fd; }
  #stepper .turnstile { font-weight: 700; margin: .2em 0; }
  #stepper .rules button { margin: .15em; font: 12px monospace; }
  #stepper .premise { font: 12px monospace; color: #555; margin-left: 1em; overflow-wrap: anywhere; }
  #steperror { color: #c62828; font-family: monospace; }
</style>
</head>
<body>
<script type="application/json" id="config">__CONFIG__</script>
<header>
  <h1>dl serve: <span id="name"></span></h1>
  <select id="models" title="open another model of this project"></select>
  <button id="check">Check</button>
  <button id="save" title="write the text to the model's file">Save</button>
  <span id="verdict" class="badge" data-status="">not checked</span>
  <span id="note"></span>
</header>
<main>
  <section id="left">
    <div class="how" id="file"></div>
    <textarea id="text" spellcheck="false" aria-label="the model (.kyx)"></textarea>
    <ul id="errors" aria-live="polite"></ul>
    <div class="how" id="how"></div>
    <div id="formulas"></div>
  </section>
  <section id="right" aria-live="polite"><div id="result"></div>
    <div id="stepper" hidden>
      <h2 style="font-size:1em">Step by hand <button id="undo">Undo</button>
        <span class="how">every step is a kernel rule application; Check gives the verdict</span></h2>
      <div id="steperror"></div>
      <div id="goals"></div>
    </div>
  </section>
</main>
<script>
"use strict";
const config = JSON.parse(document.getElementById("config").textContent);
const $ = (id) => document.getElementById(id);
const RANK = {proved: 0, open: 1, refuted: 2, error: 3};
let busy = false;

function el(tag, attrs, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  for (const c of children) e.append(c);
  return e;
}

async function call(path, body) {
  const init = {headers: {"X-DL-Token": config.token}};
  if (body !== undefined) {
    init.method = "POST";
    init.headers["Content-Type"] = "application/json";
    init.body = JSON.stringify(body);
  }
  const r = await fetch(path, init);
  let data;
  try { data = await r.json(); } catch (e) { data = {message: await r.text()}; }
  if (!r.ok) throw new Error(data.message || r.statusText);
  return data;
}

function showModel(m) {
  $("name").textContent = m.name;
  $("file").textContent = m.file + (m.proof ? "  (proof script " + m.proof + ")" : "");
  $("how").textContent = m.how;
  $("text").value = m.text;
  $("errors").replaceChildren();
  $("result").replaceChildren();
  setVerdict("", "not checked");
  const sel = $("models");
  sel.replaceChildren(...m.models.map((n) => el("option", n === m.name ? {selected: ""} : {}, n)));
  sel.hidden = m.models.length < 2;
  if (m.read_error) $("note").textContent = m.read_error;
  const f = $("formulas");
  f.replaceChildren();
  if (m.formulas.length) f.append(el("div", {class: "how"}, "The proof script's formulas (edit, then Check):"));
  for (const x of m.formulas) {
    const t = el("textarea", {id: "py-" + x.name, "data-name": x.name, spellcheck: "false"});
    t.value = x.text;
    f.append(el("label", {for: "py-" + x.name}, x.name), t);
  }
}

function formulas() {
  const out = {};
  for (const t of document.querySelectorAll("#formulas textarea")) out[t.dataset.name] = t.value;
  return out;
}

function setVerdict(status, text) {
  const v = $("verdict");
  v.className = "badge " + status;
  v.dataset.status = status;
  v.textContent = text;
}

// the obligations as a tree: a label "Step › cut 1 › dI init" is a path of three nodes
function tree(obligations) {
  const root = {children: new Map(), items: []};
  for (const o of obligations) {
    let node = root;
    for (const part of (o.label || "arithmetic").split(" \\u203a ")) {
      if (!node.children.has(part)) node.children.set(part, {children: new Map(), items: []});
      node = node.children.get(part);
    }
    node.items.push(o);
  }
  return root;
}

function worst(node) {
  let s = "proved";
  for (const o of node.items) if (RANK[o.status] > RANK[s]) s = o.status;
  for (const c of node.children.values()) { const w = worst(c); if (RANK[w] > RANK[s]) s = w; }
  return s;
}

function changedIn(node) {
  return node.items.some((o) => o.before !== undefined && o.before !== null && o.before !== o.status)
      || [...node.children.values()].some(changedIn);
}

function counterexample(cex) {
  const d = el("div", {class: "cex", title: "a counterexample to this obligation (exact rationals)"});
  for (const [k, v] of Object.entries(cex)) d.append(el("span", {}, k + " = " + v));
  return d;
}

function renderNode(name, node) {
  const status = worst(node);
  const li = el("li", {class: status, "data-status": status});
  if (changedIn(node)) li.classList.add("changed");
  const head = [el("span", {class: "badge " + status}, status), " ", name];
  for (const o of node.items) {
    if (o.before && o.before !== o.status) head.push(" ", el("span", {class: "was"}, "(was " + o.before + ")"));
    else if (o.before === null) head.push(" ", el("span", {class: "was"}, "(new)"));
  }
  const extra = [];
  for (const o of node.items) {
    if (o.counterexample) {         // the reason lists it too: shown once, as name = value
      extra.push(el("div", {class: "reason"}, "counterexample to this obligation:"),
                 counterexample(o.counterexample));
    } else if (o.status !== "proved" && o.reason) {
      extra.push(el("div", {class: "reason"}, o.reason));
    }
  }
  if (node.children.size) {
    const ul = el("ul", {class: "tree"});
    for (const [n, c] of node.children) ul.append(renderNode(n, c));
    const d = el("details", status !== "proved" ? {open: ""} : {}, el("summary", {}, ...head), ...extra, ul);
    li.append(d);
  } else {
    li.append(...head, ...extra);
  }
  return li;
}

function showResult(doc) {
  document.body.dataset.checks = Number(document.body.dataset.checks || 0) + 1;
  const errors = $("errors");
  errors.replaceChildren(...doc.errors.map((e) => {
    const li = el("li", {"data-line": e.line, "data-col": e.col}, e.message);
    const box = e.field ? $("py-" + e.field) : $("text");
    li.addEventListener("click", () => goTo(box, e.line, e.col));
    return li;
  }));
  const out = $("result");
  out.replaceChildren();
  if (doc.error) {
    setVerdict("error", "error");
    out.append(el("div", {class: "entry error", "data-status": "error"},
                  el("span", {class: "badge error"}, "error"), " ", doc.error));
    return;
  }
  let overall = doc.entries.length ? "proved" : "error";
  for (const e of doc.entries) {
    if (RANK[e.status] > RANK[overall]) overall = e.status;
    const n = e.obligations.length, ok = e.obligations.filter((o) => o.status === "proved").length;
    const box = el("div", {class: "entry " + e.status, "data-status": e.status, "data-index": e.index},
                   el("span", {class: "badge " + e.status}, e.status), " #" + e.index + " " + e.name,
                   el("div", {class: "how"}, e.method + " \\u2014 " + ok + "/" + n + " obligations proved"));
    if (e.changed.length) box.append(el("div", {class: "was"}, "changed since the last check: " + e.changed.join("; ")));
    if (e.message && e.status !== "proved") box.append(el("div", {class: "message"}, e.message));
    if (!e.input_error) {
      const b = el("button", {class: "step-start", "data-index": e.index}, "Step by hand");
      b.addEventListener("click", () => startSteps(e.index));
      box.append(b);
    }
    const root = tree(e.obligations);
    const ul = el("ul", {class: "tree"});
    for (const [name, c] of root.children) ul.append(renderNode(name, c));
    box.append(ul);
    out.append(box);
  }
  setVerdict(overall, overall);
}

function goTo(t, line, col) {
  if (!t) return;
  const lines = t.value.split("\\n");
  let at = 0;
  for (let i = 0; i < line - 1 && i < lines.length; i++) at += lines[i].length + 1;
  at += Math.max(0, col - 1);
  t.focus();
  t.setSelectionRange(at, at + 1);
}

async function check() {
  if (busy) return;
  busy = true;
  $("check").disabled = true;
  setVerdict("checking", "checking\\u2026");
  $("note").textContent = "";
  try {
    showResult(await call("/api/check", {text: $("text").value, formulas: formulas()}));
  } catch (e) {
    setVerdict("error", "error");
    $("note").textContent = e.message;
  } finally {
    busy = false;
    $("check").disabled = false;
  }
}

// ── stepping: the server applies kernel rules; the page shows subgoals and rule choices ──
async function stepCall(action, body) {
  $("steperror").textContent = "";
  try { return await call("/api/step/" + action, body); }
  catch (e) { $("steperror").textContent = e.message; return null; }
}

async function startSteps(index) {
  $("stepper").hidden = false;             // also to show why it could not start
  $("goals").replaceChildren();
  const st = await stepCall("start", {text: $("text").value, index});
  if (st) showGoals(st);
}

function showGoals(st) {
  const goals = $("goals");
  goals.replaceChildren();
  if (st.closed) goals.append(el("div", {class: "proved", id: "closed"},
                                 el("span", {class: "badge proved"}, "no subgoals left"),
                                 " after " + st.steps + " steps"));
  st.subgoals.forEach((g, i) => {
    const box = el("div", {class: "goal", "data-goal": i}, el("div", {class: "how"}, "subgoal " + (i + 1)));
    const line = (f) => {
      const d = el("div", {class: "fml", "data-pos": f.pos}, f.pos + ":  " + f.text);
      d.addEventListener("click", () => showRules(i, f.pos, d));
      return d;
    };
    box.append(...g.ante.map(line), el("div", {class: "turnstile"}, "\u22a2"), ...g.succ.map(line));
    const qe = el("button", {class: "qe"}, "qe (real arithmetic, z3)");
    qe.addEventListener("click", async () => { const s = await stepCall("apply", {goal: i, rule: "qe"}); if (s) showGoals(s); });
    box.append(el("div", {class: "rules"}), qe);
    goals.append(box);
  });
}

async function showRules(goal, pos, line) {
  document.querySelectorAll("#stepper .fml.picked").forEach((x) => x.classList.remove("picked"));
  line.classList.add("picked");
  const data = await stepCall("rules", {goal, pos});
  if (!data) return;
  const where = line.parentElement.querySelector(".rules");
  where.replaceChildren(el("div", {class: "how"}, "rules at " + pos + ":"));
  for (const r of data.rules) {
    const b = el("button", {"data-rule": r.rule}, r.rule);
    const apply = async (formula) => {
      const s = await stepCall("apply", {goal, rule: r.rule, pos, formula});
      if (s) showGoals(s);
    };
    if (r.needs) {
      const input = el("input", {placeholder: r.needs, size: 40, "data-for": r.rule});
      b.addEventListener("click", () => apply(input.value));
      where.append(el("div", {}, b, " ", input));
    } else {
      b.addEventListener("click", () => apply(""));
      const premises = r.premises.map((p) => el("div", {class: "premise"},
          (p.ante.map((f) => f.text).join(", ") || "") + "  \u22a2  " + p.succ.map((f) => f.text).join(", ")));
      where.append(el("div", {}, b, r.premises.length ? "" : " (closes the goal)", ...premises));
    }
  }
}

$("undo").addEventListener("click", async () => { const s = await stepCall("undo", {}); if (s) showGoals(s); });
$("check").addEventListener("click", check);
$("save").addEventListener("click", async () => {
  if (!confirm("Write this text to " + $("file").textContent + "?")) return;
  try { $("note").textContent = (await call("/api/save", {text: $("text").value})).message; }
  catch (e) { $("note").textContent = e.message; }
});
$("models").addEventListener("change", async () => {
  try { showModel(await call("/api/open", {name: $("models").value})); check(); }
  catch (e) { $("note").textContent = e.message; }
});
call("/api/model").then((m) => { showModel(m); check(); })
                  .catch((e) => { $("note").textContent = e.message; });
</script>
</body>
</html>
"""
