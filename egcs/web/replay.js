// egcs replay: what the building looks like at a time t, from an egcs-replay/1 trace
// (the format is documented in egcs/replay.py), and the page that plays it.
// The frame logic (prepare, frameAt) has no DOM and runs in Node for the tests.
(function (root) {
  "use strict";

  const FORMAT = "egcs-replay/1";
  const J_PER_KWH = 3.6e6;

  // The index of the last element of sorted `keys` that is <= t, or -1.
  function lastAtOrBefore(keys, t) {
    let lo = 0;
    let hi = keys.length;
    while (lo < hi) {
      const mid = (lo + hi) >> 1;
      if (keys[mid] <= t) lo = mid + 1;
      else hi = mid;
    }
    return lo - 1;
  }

  // Index a trace once: each car's runs and door cycles in time order, cumulative energy.
  function prepare(trace) {
    if (trace.format !== FORMAT) {
      throw new Error(`replay: trace format must be ${FORMAT} (got ${trace.format})`);
    }
    const perCar = (rows) => {
      const cars = Array.from({ length: trace.cars }, () => ({ rows: [], starts: [] }));
      for (const row of rows) {
        cars[row[0]].rows.push(row);
        cars[row[0]].starts.push(row[1]);
      }
      return cars;
    };
    const charges = trace.energy.charges;
    const chargeTimes = charges.map((c) => c[0]);
    const chargeSums = [];
    let sum = 0;
    for (const c of charges) chargeSums.push((sum += c[2]));
    return {
      trace,
      runs: perCar(trace.runs),
      doors: perCar(trace.doors),
      chargeTimes,
      chargeSums,
    };
  }

  // How far a run has got by time t (floors; 0 while it turns round before its first
  // piece) and the joules it has drawn so far (linear in distance within each piece).
  function progress(run, t) {
    const [, , arrive, from, to, , pieces] = run;
    let x = 0;
    let joules = 0;
    for (const [begin, end, x0, v, a, perFloor] of pieces) {
      if (t < begin) break;
      const tau = (end === null ? t : Math.min(t, end)) - begin;
      x = x0 + v * tau + 0.5 * a * tau * tau;
      joules += perFloor * (x - x0);
    }
    if (arrive !== null) x = Math.min(x, Math.abs(to - from));
    return { x, joules };
  }

  // A car at time t: position (floors), state (rest | moving | doors), sense of motion,
  // the direction its open doors serve, and the joules of its run or door cycle so far.
  function carAt(prepared, car, t) {
    const runs = prepared.runs[car];
    const doors = prepared.doors[car];
    const r = lastAtOrBefore(runs.starts, t);
    const run = r >= 0 ? runs.rows[r] : null;
    const d = lastAtOrBefore(doors.starts, t);
    const cycle = d >= 0 ? doors.rows[d] : null;
    if (cycle && (cycle[2] === null || t < cycle[2])) {
      const joules = prepared.trace.energy.door_w * (t - cycle[1]);
      return { position: cycle[3], state: "doors", sense: 0, served: cycle[4], joules };
    }
    if (run && (run[2] === null || t < run[2])) {
      const { x, joules } = progress(run, t);
      return { position: run[3] + run[5] * x, state: "moving", sense: run[5], served: 0, joules };
    }
    const latest = Math.max(run ? run[2] : -Infinity, cycle ? cycle[2] : -Infinity);
    let floor = prepared.trace.start_floors[car];
    if (run && latest === run[2]) floor = run[4];
    else if (cycle) floor = cycle[3];
    return { position: floor, state: "rest", sense: 0, served: 0, joules: 0 };
  }

  // Everything the page shows at time t (held at the trace's end once its day is over).
  // `recentS`: how far back a boarding or alighting still counts as just happened.
  function frameAt(prepared, time, recentS = 0) {
    const trace = prepared.trace;
    const t = Math.min(time, trace.end_s);
    const p = trace.passengers;
    const floors = trace.floors;
    const cars = [];
    for (let i = 0; i < trace.cars; i++) {
      cars.push({ ...carAt(prepared, i, t), riders: 0, load_kg: 0, boarded: 0, alighted: 0 });
    }
    const waits = { up: [], down: [] }; // per floor: the waits (s) of those waiting there
    for (let f = 0; f <= floors; f++) {
      waits.up.push([]);
      waits.down.push([]);
    }
    let arrived = 0;
    let delivered = 0;
    let waitSum = 0; // over the delivered, as the episode's metrics count it
    let abandoned = 0;
    for (let k = 0; k < p.arrival_s.length; k++) {
      const arrival = p.arrival_s[k];
      if (arrival > t) continue;
      arrived++;
      const board = p.board_s[k];
      const alight = p.alight_s[k];
      const abandon = p.abandon_s[k];
      if (board !== null && board <= t) {
        const car = cars[p.car[k]];
        if (alight !== null && alight <= t) {
          delivered++;
          waitSum += board - arrival;
          if (t - alight <= recentS) car.alighted++;
        } else {
          car.riders++;
          car.load_kg += p.weight_kg[k];
          if (t - board <= recentS) car.boarded++;
        }
      } else if (abandon !== null && abandon <= t) {
        abandoned++;
      } else {
        const side = p.destination[k] > p.origin[k] ? waits.up : waits.down;
        side[p.origin[k]].push(t - arrival);
      }
    }
    const c = lastAtOrBefore(prepared.chargeTimes, t);
    const joules =
      (c >= 0 ? prepared.chargeSums[c] : 0) +
      cars.reduce((j, car) => j + car.joules, 0) +
      trace.energy.standby_w * trace.cars * (t - trace.start_s);
    const count = (side) => side.reduce((n, w) => n + w.length, 0);
    return {
      t,
      ended: time >= trace.end_s,
      cars,
      waits,
      arrived,
      waiting: count(waits.up) + count(waits.down),
      riding: cars.reduce((n, car) => n + car.riders, 0),
      delivered,
      abandoned,
      mean_wait_s: delivered ? waitSum / delivered : null,
      energy_kwh: joules / J_PER_KWH,
    };
  }

  // HH:MM:SS of a time of day, truncated to the second (as egcs.render.clock_text).
  function clockText(t) {
    const s = Math.floor(t);
    const pad = (n) => String(n).padStart(2, "0");
    return `${pad(Math.floor(s / 3600))}:${pad(Math.floor(s / 60) % 60)}:${pad(s % 60)}`;
  }

  const api = { FORMAT, prepare, frameAt, carAt, clockText, lastAtOrBefore };
  if (typeof module !== "undefined" && module.exports) module.exports = api;
  root.EgcsFrames = api;

  // --- the page -----------------------------------------------------------------------
  if (typeof document === "undefined") return;

  const WAIT_RED_S = 120; // a waiting dot is green at 0 s and red from this wait on
  const MAX_DOTS = 10;

  function el(tag, cls, parent, text) {
    const node = document.createElement(tag);
    if (cls) node.className = cls;
    if (text !== undefined) node.textContent = text;
    if (parent) parent.appendChild(node);
    return node;
  }

  function waitColour(waitS) {
    const hue = 120 * (1 - Math.min(waitS / WAIT_RED_S, 1));
    return `hsl(${hue.toFixed(0)}, 75%, 42%)`;
  }

  // One building: the halls on the left, a shaft per car.
  function buildPanel(parent, prepared, floorPx) {
    const trace = prepared.trace;
    const section = el("section", "panel", parent);
    section.dataset.label = trace.label;
    el("h2", null, section, trace.label);
    const metrics = el("div", "metrics", section);
    const building = el("div", "building", section);
    building.style.height = `${trace.floors * floorPx}px`;
    const halls = el("div", "halls", building);
    const hallCells = { up: [], down: [] };
    for (let f = trace.floors; f >= 1; f--) {
      const row = el("div", "floor", halls);
      row.style.height = `${floorPx}px`;
      el("span", "label", row, String(f));
      for (const side of ["up", "down"]) {
        const cell = el("span", `hall ${side}`, row);
        cell.dataset.floor = String(f);
        cell.dataset.direction = side;
        cell.dataset.count = "0";
        hallCells[side][f] = cell;
      }
    }
    const carNodes = [];
    for (let i = 0; i < trace.cars; i++) {
      const shaft = el("div", "shaft", building);
      const car = el("div", "car", shaft);
      car.style.height = `${floorPx - 2}px`;
      car.dataset.car = String(i);
      const fill = el("span", "fill", car);
      carNodes.push({ car, fill, text: el("span", "riders", car), flash: el("span", "flash", car) });
    }
    return { prepared, section, metrics, hallCells, carNodes, floorPx };
  }

  function drawHall(cell, waits) {
    cell.dataset.count = String(waits.length);
    cell.replaceChildren();
    if (!waits.length) return;
    const arrow = cell.dataset.direction === "up" ? "\u25B2" : "\u25BC";
    el("b", null, cell, `${arrow}${waits.length}`);
    const shown = waits.slice().sort((a, b) => b - a).slice(0, MAX_DOTS);
    for (const w of shown) {
      const dot = el("i", "dot", cell);
      dot.style.background = waitColour(w);
      dot.title = `waiting ${w.toFixed(0)} s`;
    }
  }

  function drawPanel(panel, t, recentS) {
    const frame = frameAt(panel.prepared, t, recentS);
    const floors = panel.prepared.trace.floors;
    for (const side of ["up", "down"]) {
      for (let f = 1; f <= floors; f++) drawHall(panel.hallCells[side][f], frame.waits[side][f]);
    }
    frame.cars.forEach((state, i) => {
      const { car, fill, text, flash } = panel.carNodes[i];
      car.style.bottom = `${(state.position - 1) * panel.floorPx}px`;
      car.dataset.position = state.position.toFixed(3);
      car.dataset.state = state.state;
      car.dataset.riders = String(state.riders);
      car.dataset.load = state.load_kg.toFixed(1);
      const full = Math.min(state.load_kg / panel.prepared.trace.capacity_kg, 1);
      fill.style.height = `${(100 * full).toFixed(1)}%`;
      car.className = `car ${state.state}`;
      const way = state.state === "doors" ? (state.served === 1 ? 1 : -1) : state.sense;
      const arrow = way > 0 ? "\u25B2" : way < 0 ? "\u25BC" : "";
      text.textContent = `${state.riders}${arrow}`;
      car.title = `car ${i}: ${state.riders} riders, ${state.load_kg.toFixed(0)} kg, ${state.state}`;
      const marks = [];
      if (state.boarded) marks.push(`+${state.boarded}`);
      if (state.alighted) marks.push(`\u2212${state.alighted}`);
      flash.textContent = marks.join(" ");
    });
    const m = panel.metrics;
    m.dataset.delivered = String(frame.delivered);
    m.dataset.waiting = String(frame.waiting);
    const wait = frame.mean_wait_s === null ? "n/a" : `${frame.mean_wait_s.toFixed(1)} s`;
    m.dataset.ended = String(frame.ended);
    m.textContent =
      `delivered ${frame.delivered} \u00B7 waiting ${frame.waiting} \u00B7 riding ` +
      `${frame.riding} \u00B7 abandoned ${frame.abandoned}\nmean wait ${wait} \u00B7 ` +
      `energy ${frame.energy_kwh.toFixed(2)} kWh` +
      (frame.ended ? ` \u00B7 day over at ${clockText(frame.t)}` : "");
  }

  function start() {
    const traces = JSON.parse(document.getElementById("egcs-traces").textContent);
    const prepared = traces.map(prepare);
    const t0 = Math.min(...traces.map((tr) => tr.start_s));
    const t1 = Math.max(...traces.map((tr) => tr.end_s));
    const floors = Math.max(...traces.map((tr) => tr.floors));
    const floorPx = Math.max(9, Math.min(30, Math.floor(640 / floors)));
    const panelsNode = document.getElementById("panels");
    const panels = prepared.map((p) => buildPanel(panelsNode, p, floorPx));
    const play = document.getElementById("play");
    const speed = document.getElementById("speed");
    const scrub = document.getElementById("scrub");
    const clock = document.getElementById("clock");
    scrub.min = String(t0);
    scrub.max = String(t1);
    let t = t0;
    let playing = false;
    let lastFrame = null;

    function show(time) {
      t = Math.min(Math.max(time, t0), t1);
      clock.textContent = clockText(t);
      clock.dataset.t = String(t);
      scrub.value = String(t);
      const recentS = Math.max(2, Number(speed.value) * 0.5);
      for (const panel of panels) drawPanel(panel, t, recentS);
    }

    function setPlaying(on) {
      playing = on && t < t1;
      play.textContent = playing ? "Pause" : "Play";
      play.dataset.playing = String(playing);
      lastFrame = null;
      if (playing) requestAnimationFrame(tick);
    }

    function tick(now) {
      if (!playing) return;
      if (lastFrame !== null) show(t + ((now - lastFrame) / 1000) * Number(speed.value));
      lastFrame = now;
      if (t >= t1) setPlaying(false);
      else requestAnimationFrame(tick);
    }

    play.addEventListener("click", () => setPlaying(!playing));
    scrub.addEventListener("input", () => show(Number(scrub.value)));
    speed.addEventListener("change", () => show(t));
    const fromHash = /t=([0-9.]+)/.exec(location.hash);
    show(fromHash ? Number(fromHash[1]) : t0);
    root.egcsReplay = {
      seek: show,
      play: () => setPlaying(true),
      pause: () => setPlaying(false),
      time: () => t,
      range: () => [t0, t1],
    };
  }

  if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", start);
  else start();
})(typeof window !== "undefined" ? window : globalThis);
