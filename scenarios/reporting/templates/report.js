// Sortable tables and the per-run drill-down of the campaign report (no library, no network).
"use strict";

function sortKey(cell) {
  const text = cell.dataset.sort;
  if (text === undefined || text === "") return null;          // blank ("–") sorts last
  const value = Number(text);
  return Number.isNaN(value) ? text : value;
}

function compareKeys(a, b) {
  if (typeof a === "number" && typeof b === "number") return a - b;
  return String(a).localeCompare(String(b), undefined, { numeric: true });
}

function sortTable(table, column, th) {
  const ascending = th.getAttribute("aria-sort") !== "ascending";
  table.querySelectorAll("thead th").forEach((h) => h.removeAttribute("aria-sort"));
  th.setAttribute("aria-sort", ascending ? "ascending" : "descending");
  const body = table.tBodies[0];
  const rows = Array.from(body.rows);
  rows.sort((r, s) => {
    const a = sortKey(r.cells[column]);
    const b = sortKey(s.cells[column]);
    if (a === null || b === null) return (a === null) - (b === null);
    return ascending ? compareKeys(a, b) : compareKeys(b, a);
  });
  rows.forEach((row) => body.appendChild(row));
}

document.querySelectorAll("table.sortable").forEach((table) => {
  table.querySelectorAll("thead th").forEach((th, column) => {
    const button = th.querySelector("button");
    if (button) button.addEventListener("click", () => sortTable(table, column, th));
  });
});

function showRun(id) {
  const detail = document.getElementById(id);
  if (!detail || !detail.classList.contains("run-detail")) return;
  const scenario = detail.closest("section.scenario");
  scenario.querySelectorAll(".run-detail").forEach((d) => { d.hidden = d !== detail; });
  scenario.querySelectorAll("tr[data-run]").forEach((tr) => {
    tr.setAttribute("aria-selected", String(tr.dataset.run === id));
  });
  detail.scrollIntoView({ block: "nearest" });
}

document.querySelectorAll("tr[data-run]").forEach((tr) => {
  const open = () => { window.location.hash = tr.dataset.run; showRun(tr.dataset.run); };
  tr.addEventListener("click", open);
  tr.addEventListener("keydown", (event) => { if (event.key === "Enter") open(); });
});

document.querySelectorAll(".run-detail .close").forEach((button) => {
  button.addEventListener("click", () => {
    const detail = button.closest(".run-detail");
    detail.hidden = true;
    document.querySelectorAll(`tr[data-run="${detail.id}"]`).forEach((tr) => {
      tr.setAttribute("aria-selected", "false");
    });
  });
});

window.addEventListener("hashchange", () => showRun(window.location.hash.slice(1)));
if (window.location.hash) showRun(window.location.hash.slice(1));
