/* ehsd serve — the browser front end (no inline script: the server's CSP forbids it). */
(function () {
  "use strict";

  var PD_KINDS = { "real-pd": true, "ideal-pd": true };
  var CHARACTERS = ["monotonic", "aperiodic", "oscillatory", "unstable", "unresolved"];
  var CHAR_COLOURS = ["#4caf7d", "#9ccc65", "#ffb74d", "#e57373", "#bdbdbd"];
  var PLOT_CONFIG = { displaylogo: false, responsive: true, modeBarButtonsToRemove: ["select2d", "lasso2d"] };
  var SLIDER_STEPS = 1000;

  var S = {
    setup: null,
    kind: null,
    params: {},          // the selected kind's parameters
    perKind: {},         // remembered parameters of every kind visited
    drive: {},
    physical: {},        // the physical drive's parameters, when the configuration has one
    step: 27, band: 0.02, reversal: 1e-6,
    constraints: {},
    nonlinear: false,
    controls: {},        // name -> slider control (params: "param-<n>", drive: "drive-<n>")
    tab: "map",
    mapKey: null, mapData: null, mapDirty: true,
    last: null,          // last design result
    busy: false
  };

  var $ = function (id) { return document.getElementById(id); };

  /* ---------- formatting ---------- */
  function sig(x, n) {
    if (x === null || x === undefined) return "—";
    if (typeof x === "string") return x;
    if (!isFinite(x)) return x > 0 ? "∞" : (x < 0 ? "−∞" : "—");
    if (x === 0) return "0";
    var a = Math.abs(x);
    if (a >= 1e-3 && a < 1e6) return String(Number(x.toPrecision(n)));
    return x.toExponential(n - 1).replace(/\.?0+e/, "e");
  }
  function num(x) {
    if (x === null || x === undefined) return null;
    if (typeof x === "number") return x;
    if (x === "inf" || x === "Infinity" || x === "+inf") return Infinity;
    if (x === "-inf" || x === "-Infinity") return -Infinity;
    var v = Number(x);
    return isNaN(v) ? null : v;
  }
  function prettyUnit(u) {
    if (!u) return "";
    return String(u).replace(/\*/g, "·").replace(/\^2/g, "²").replace(/\^3/g, "³").replace(/\^-1/g, "⁻¹");
  }
  function el(tag, attrs, text) {
    var e = document.createElement(tag);
    if (attrs) for (var k in attrs) {
      if (k === "class") e.className = attrs[k];
      else e.setAttribute(k, attrs[k]);
    }
    if (text !== undefined && text !== null) e.textContent = text;
    return e;
  }

  /* ---------- status ---------- */
  var statusBase = "";
  function status(text, isError) {
    var s = $("status");
    s.textContent = text;
    s.title = text;
    s.classList.toggle("error", !!isError);
  }

  /* ---------- fields with an error, and what is stale ---------- */
  // the input of a request's key: link.k (or k) -> param-k-value, drive.T_c ->
  // drive-T_c-value, physical.p_s -> physical-p_s-value, step, band, constraints.<name>
  var SIMPLE_FIELDS = { step: "input-step", band: "input-band", reversal_tol: "input-reversal" };
  function fieldOf(key) {
    if (!key) return null;
    if (SIMPLE_FIELDS[key]) return $(SIMPLE_FIELDS[key]);
    var dot = key.indexOf(".");
    var group = dot < 0 ? "link" : key.slice(0, dot), name = dot < 0 ? key : key.slice(dot + 1);
    var id = { link: "param-" + name + "-value", drive: "drive-" + name + "-value",
      physical: "physical-" + name + "-value", constraints: "cons-" + name }[group];
    return id ? $(id) : null;
  }
  var designFailed = false;
  function markField(key, message, source) {
    var input = fieldOf(key);
    if (!input) return false;
    unmark(input);
    input.setAttribute("aria-invalid", "true");
    input.classList.add("invalid");
    var note = el("div", { "class": "field-error", id: input.id + "-error", role: "alert" }, message);
    note.setAttribute("data-source", source || "field");
    input.setAttribute("aria-describedby", note.id);
    var slider = input.closest(".slider"), cell = input.closest(".num");
    if (slider) slider.appendChild(note);
    else if (cell) cell.parentNode.insertBefore(note, cell.nextSibling);
    else input.parentNode.appendChild(note);
    var box = input.closest("details");
    if (box) box.open = true;
    refreshStale();
    return true;
  }
  function unmark(input) {
    var note = $(input.id + "-error");
    if (note) note.remove();
    input.removeAttribute("aria-invalid");
    input.removeAttribute("aria-describedby");
    input.classList.remove("invalid");
  }
  function clearMarks(source) {
    var notes = document.querySelectorAll(".field-error");
    for (var i = 0; i < notes.length; i++) {
      if (source && notes[i].getAttribute("data-source") !== source) continue;
      var input = $(notes[i].id.replace(/-error$/, ""));
      if (input) unmark(input); else notes[i].remove();
    }
    refreshStale();
  }
  // the plots and figures show the last design computed: grey while an input has an error
  function refreshStale() {
    var bad = designFailed || document.querySelector(".field-error") !== null;
    $("views").classList.toggle("stale", bad);
    $("stale-note").classList.toggle("hidden", !bad);
    $("stale-note").textContent = bad ? "not of the inputs shown: an input has an error (marked); the plots and figures are of the last design computed" : "";
  }

  /* ---------- slider + number control ---------- */
  // the unit a value is shown in and its size in SI (the server's choice: the unit the
  // configuration wrote, else an engineering one; link parameters: SI)
  function shownUnit(prefix, name, meta) {
    var u = S.setup && S.setup.units && S.setup.units[prefix] && S.setup.units[prefix][name];
    if (u && num(u.factor) > 0) return { unit: u.unit, factor: num(u.factor) };
    return { unit: meta.unit || "", factor: 1 };
  }
  var PLAIN = /^\s*[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?\s*$/;
  function Control(prefix, name, meta, value, range, onChange) {
    this.name = name;
    this.prefix = prefix;
    this.id = prefix + "-" + name;
    this.onChange = onChange;
    this.lo = range[0]; this.hi = range[1]; this.log = range[2];
    this.shown = shownUnit(prefix, name, meta);
    var wrap = el("div", { "class": "slider" });
    var lab = el("label", { "class": "lab", "for": this.id + "-value" });
    lab.appendChild(el("b", null, name));
    lab.appendChild(document.createTextNode(meta.label || ""));
    this.fixedMark = el("span", { "class": "fixed hidden" }, "(fixed in tuning)");
    lab.appendChild(this.fixedMark);
    var line = el("div", { "class": "line" });
    this.range = el("input", { type: "range", id: this.id, min: "0", max: String(SLIDER_STEPS), step: "1", "aria-label": name });
    // text, not number: a value may be typed with its unit ("21 MPa", "40 L/min")
    this.box = el("input", { type: "text", id: this.id + "-value", inputmode: "decimal", spellcheck: "false", autocomplete: "off" });
    var unit = el("span", { "class": "unit", id: this.id + "-unit" }, prettyUnit(this.shown.unit));
    unit.title = this.shown.unit || "";
    this.box.title = "a number in " + (this.shown.unit ? prettyUnit(this.shown.unit) : "the unit shown") + ", or a value with its unit";
    line.appendChild(this.range); line.appendChild(this.box); line.appendChild(unit);
    wrap.appendChild(lab); wrap.appendChild(line);
    this.node = wrap;
    var self = this;
    this.range.addEventListener("input", function () {
      var v = self.fromPos(Number(self.range.value));
      self.value = v;
      self.box.value = sig(v / self.shown.factor, 4);
      self.onChange(self.name, v);
    });
    var accept = function (v) {
      self.value = v;
      self.widen(v);
      self.range.value = String(self.toPos(v));
      self.onChange(self.name, v);
    };
    // a plain number is in the unit shown; a value with a unit is read by the server
    // (ehsd's own parser, as in a configuration file)
    var typed = function (ev) {
      var text = self.box.value;
      if (self.box.classList.contains("invalid")) { unmark(self.box); refreshStale(); }
      if (text === "" || text === null) return;
      if (PLAIN.test(text)) {
        var v = Number(text) * self.shown.factor;
        if (isFinite(v)) accept(v);
        return;
      }
      if (ev.type !== "change") return;   // still typing the unit
      var body = { key: self.key(), value: text };
      if (self.prefix === "param") body.kind = S.kind;
      post("/api/quantity", body).then(function (res) {
        if (self.box.value !== text) return;   // typed on meanwhile
        var si = num(res.value);
        self.box.value = sig(si / self.shown.factor, 6);
        accept(si);
      }).catch(function (e) {
        markField(self.key(), e.message, "field");
        status(e.message, true);
      });
    };
    this.box.addEventListener("input", typed);
    this.box.addEventListener("change", typed);
    this.set(value);
  }
  Control.prototype.key = function () {
    return (this.prefix === "param" ? "link" : this.prefix) + "." + this.name;
  };
  Control.prototype.fromPos = function (p) {
    var f = p / SLIDER_STEPS;
    var v = this.log ? Math.exp(Math.log(this.lo) + f * (Math.log(this.hi) - Math.log(this.lo)))
                     : this.lo + f * (this.hi - this.lo);
    return Number(v.toPrecision(4));
  };
  Control.prototype.toPos = function (v) {
    var f;
    if (this.log) f = v > 0 ? (Math.log(v) - Math.log(this.lo)) / (Math.log(this.hi) - Math.log(this.lo)) : 0;
    else f = (v - this.lo) / (this.hi - this.lo);
    if (!isFinite(f)) f = 0;
    return Math.round(Math.max(0, Math.min(1, f)) * SLIDER_STEPS);
  };
  Control.prototype.widen = function (v) {
    if (!isFinite(v)) return;
    if (this.log) {
      if (v > 0 && v < this.lo) this.lo = v;
      if (v > this.hi) this.hi = v;
    } else {
      if (v < this.lo) this.lo = v;
      if (v > this.hi) this.hi = v;
    }
  };
  Control.prototype.set = function (v) {
    v = num(v);
    if (v === null || !isFinite(v)) v = this.log ? Math.sqrt(this.lo * this.hi) : (this.lo + this.hi) / 2;
    this.value = v;
    this.widen(v);
    this.range.value = String(this.toPos(v));
    this.box.value = sig(v / this.shown.factor, 6);
  };

  function paramRange(kindInfo, name, meta) {
    var b = kindInfo.bounds && kindInfo.bounds[name];
    var lo, hi;
    if (b && b.length === 2 && isFinite(b[0]) && isFinite(b[1]) && b[1] > b[0]) { lo = b[0]; hi = b[1]; }
    else { lo = num(meta.low); hi = num(meta.high); }
    if (lo === null || !isFinite(lo)) lo = 0;
    if (hi === null || !isFinite(hi) || hi <= lo) hi = lo + 1;
    var log = lo > 0 && hi / lo > 1e3;
    return [lo, hi, log];
  }

  /* ---------- building the controls ---------- */
  function initialParams(kind) {
    var info = S.setup.kinds[kind];
    var out = {};
    var link = S.setup.link || {};
    Object.keys(info.parameters).forEach(function (n) {
      var meta = info.parameters[n];
      var v = null;
      if (S.perKind[kind] && S.perKind[kind][n] !== undefined) v = S.perKind[kind][n];
      else if (link.type === kind && link[n] !== undefined) v = link[n];
      else if (info.values && info.values[n] !== undefined && info.values[n] !== null) v = info.values[n];
      else if (info.fixed && info.fixed[n] !== undefined) v = info.fixed[n];
      else if (meta["default"] !== undefined && meta["default"] !== null) v = meta["default"];
      else {
        var r = paramRange(info, n, meta);
        v = r[2] ? Math.sqrt(r[0] * r[1]) : (r[0] + r[1]) / 2;
        v = Number(v.toPrecision(2));
      }
      out[n] = num(v);
    });
    return out;
  }

  function buildParams() {
    var box = $("params");
    box.textContent = "";
    Object.keys(S.controls).forEach(function (k) { if (k.indexOf("param-") === 0) delete S.controls[k]; });
    var info = S.setup.kinds[S.kind];
    $("formula").textContent = (info.title ? info.title + ": " : "") + (info.formula || "");
    var names = Object.keys(info.parameters);
    if (!names.length) box.appendChild(el("div", { "class": "note" }, "this kind has no parameters"));
    names.forEach(function (n) {
      var meta = info.parameters[n];
      var c = new Control("param", n, meta, S.params[n], paramRange(info, n, meta), onParam);
      if (info.fixed && info.fixed[n] !== undefined) c.fixedMark.classList.remove("hidden");
      S.controls["param-" + n] = c;
      box.appendChild(c.node);
    });
  }

  function buildDrive() {
    var box = $("drive-params");
    box.textContent = "";
    Object.keys(S.setup.drive).forEach(function (n) {
      var meta = S.setup.drive[n];
      var v = num(meta.value);
      var r = v > 0 ? [v / 3, v * 3, true] : paramRange({}, n, meta);
      var c = new Control("drive", n, meta, v, r, onDrive);
      S.controls["drive-" + n] = c;
      box.appendChild(c.node);
    });
  }

  // with a physical drive its parameters are the controls; the linear ones are derived
  function buildPhysical() {
    var box = $("physical-params");
    box.textContent = "";
    var meta = S.setup.physical_parameters || {};
    var section = null;
    Object.keys(meta).forEach(function (n) {
      var m = meta[n];
      if (m.section !== section) {
        section = m.section;
        box.appendChild(el("div", { "class": "section-name" }, section));
      }
      var v = num(m.value);
      var r = v > 0 ? [v / 3, v * 3, true] : paramRange({}, n, m);
      var c = new Control("physical", n, m, v, r, onPhysical);
      S.controls["physical-" + n] = c;
      box.appendChild(c.node);
    });
  }
  function onPhysical(name, v) {
    S.physical[name] = v;
    mapChanged();
    scheduleDesign();
  }

  function onParam(name, v) {
    S.params[name] = v;
    S.perKind[S.kind] = Object.assign({}, S.params);
    if (name === "T_in") mapChanged();
    scheduleDesign();
  }
  function onDrive(name, v) {
    S.drive[name] = v;
    mapChanged();
    scheduleDesign();
  }

  function setKind(kind, params) {
    var carry = {};
    if (!params && PD_KINDS[kind] && PD_KINDS[S.kind] && kind !== S.kind && !S.perKind[kind]) {
      carry = { k: S.params.k, T: S.params.T };   // the two PD links share k and T
    }
    S.kind = kind;
    $("kind").value = kind;
    S.params = Object.assign(initialParams(kind), carry, params || {});
    S.perKind[kind] = Object.assign({}, S.params);
    buildParams();
    updateMapTab();
    mapChanged();
  }

  function setParams(link) {
    var kind = link.type || S.kind;
    var p = {};
    Object.keys(link).forEach(function (k) { if (k !== "type") p[k] = num(link[k]); });
    if (kind !== S.kind) { setKind(kind, p); return; }
    var tinChanged = false;
    Object.keys(p).forEach(function (k) {
      if (S.controls["param-" + k]) {
        if (k === "T_in" && p[k] !== S.params[k]) tinChanged = true;
        S.params[k] = p[k];
        S.controls["param-" + k].set(p[k]);
      }
    });
    S.perKind[kind] = Object.assign({}, S.params);
    if (tinChanged) mapChanged();
  }

  /* ---------- the other inputs ---------- */
  function readNumber(id) {
    var s = $(id).value;
    if (s === "" || s === null) return null;
    var v = Number(s);
    return isFinite(v) ? v : null;
  }
  function bindInputs() {
    $("input-step").value = sig(S.step, 6);
    $("input-band").value = sig(S.band * 100, 6);
    $("input-reversal").value = sig(S.reversal * 1e6, 6);
    var onStep = function () {
      var a = readNumber("input-step"), b = readNumber("input-band"), c = readNumber("input-reversal");
      if (a !== null) S.step = a;
      if (b !== null) S.band = b / 100;
      if (c !== null) S.reversal = c * 1e-6;
      mapChanged();
      scheduleDesign();
    };
    ["input-step", "input-band", "input-reversal"].forEach(function (id) {
      $(id).addEventListener("input", onStep);
    });
    var cons = S.setup.constraints || {};
    Object.keys(cons).forEach(function (k) { S.constraints[k] = cons[k]; });
    ["max_overshoot", "max_reversals", "min_phase_margin", "min_gain_margin", "max_noise_gain"].forEach(function (k) {
      var input = $("cons-" + k);
      var v = num(cons[k]);
      input.value = v === null || v === undefined ? "" : String(v);
      input.addEventListener("input", function () {
        if (input.value !== "" && !isFinite(Number(input.value))) return;
        S.constraints[k] = input.value === "" ? null : Number(input.value);
        scheduleDesign();
      });
    });
    if (S.setup.physical) {
      $("nonlinear-row").classList.remove("hidden");
      $("nonlinear").addEventListener("change", function () {
        S.nonlinear = $("nonlinear").checked;
        scheduleDesign();
      });
    }
    $("drive-reset").addEventListener("click", function () {
      Object.keys(S.setup.drive).forEach(function (n) {
        S.drive[n] = num(S.setup.drive[n].value);
      });
      buildDrive();
      mapChanged();
      scheduleDesign();
    });
  }

  /* ---------- request bodies ---------- */
  function linkBody() {
    var l = { type: S.kind };
    Object.keys(S.params).forEach(function (k) { l[k] = S.params[k]; });
    return l;
  }
  function constraintsBody() {
    var c = {};
    Object.keys(S.constraints).forEach(function (k) { c[k] = S.constraints[k]; });
    return c;
  }
  function designBody() {
    var b = {
      drive: Object.assign({}, S.drive), link: linkBody(), step: S.step, band: S.band,
      reversal_tol: S.reversal, constraints: constraintsBody()
    };
    if (S.setup.physical) {
      b.nonlinear = S.nonlinear;
      delete b.drive;   // derived from the physical drive
      b.physical = Object.assign({}, S.physical);
    }
    return b;
  }

  // this page's name for the server, which answers an older design request of the same
  // client "409 superseded" when a newer one is waiting
  var CLIENT = "page-" + Math.random().toString(36).slice(2, 12) + "-" + Date.now().toString(36);
  function post(url, body, signal) {
    return fetch(url, {
      method: "POST", headers: { "Content-Type": "application/json", "X-Ehsd-Client": CLIENT },
      body: JSON.stringify(body), signal: signal
    }).then(function (r) {
      return r.text().then(function (text) {
        var data = null;
        try { data = text ? JSON.parse(text) : null; } catch (e) { data = null; }
        if (r.status === 409 && data && data.error === "superseded") return { superseded: true };
        if (!r.ok) {
          var msg = data && data.error ? data.error : ("HTTP " + r.status + (text ? ": " + text.slice(0, 200) : ""));
          var err = new Error(msg); err.server = true; err.key = data && data.key; throw err;
        }
        if (data === null) { var e2 = new Error("the server's answer is no JSON"); e2.server = true; throw e2; }
        return data;
      });
    });
  }
  function isAbort(e) { return e && (e.name === "AbortError"); }

  /* ---------- the design ---------- */
  var designTimer = null, designCtl = null, designSeq = 0;
  function scheduleDesign() {
    if (designTimer) clearTimeout(designTimer);
    designTimer = setTimeout(runDesign, 60);
  }
  function runDesign() {
    designTimer = null;
    if (designCtl) designCtl.abort();
    var ctl = new AbortController();
    designCtl = ctl;
    var seq = ++designSeq;
    status("computing the design…");
    var t0 = performance.now();
    post("/api/design", designBody(), ctl.signal).then(function (res) {
      if (seq !== designSeq || res.superseded) return;
      designCtl = null;
      S.last = res;
      designFailed = false;
      clearMarks("design");
      render(res);
      var wall = Math.round(performance.now() - t0);
      statusBase = "design: " + (res.figures && res.figures.character ? res.figures.character : "") +
        (res.feasible === true ? ", feasible" : res.feasible === false ? ", infeasible" : "") +
        " · server " + (res.ms !== undefined ? sig(num(res.ms), 3) + " ms" : "?") + " (round trip " + wall + " ms)";
      status(statusBase + mapStatus());
    }).catch(function (e) {
      if (isAbort(e) || seq !== designSeq) return;
      designCtl = null;
      designFailed = true;
      clearMarks("design");
      if (e.server) markField(e.key, e.message, "design");
      refreshStale();
      status("design: " + e.message, true);
    });
  }

  function render(res) {
    try { renderFigures(res); } catch (e) { reportError("figures", e); }
    try { renderStep(res); } catch (e) { reportError("step plot", e); }
    try { if (S.tab === "bode") renderBode(res); } catch (e) { reportError("Bode plot", e); }
    try { if (S.tab === "poles") renderPoles(res); } catch (e) { reportError("poles plot", e); }
    try { if (S.tab === "map") updateMapMarker(); } catch (e) { reportError("map", e); }
  }
  function reportError(what, e) {
    status(what + ": " + (e && e.message ? e.message : e), true);
  }

  /* ---------- figures table ---------- */
  var ROWS = [
    { name: "settling_time", label: "settling time", get: function (r) { return r.figures.settling_time; }, fmt: function (v) { return v === null ? "not settled" : sig(v, 4) + " s"; }, checks: ["max_settling_time"] },
    { name: "rise_time", label: "rise time", get: function (r) { return r.figures.rise_time; }, fmt: function (v) { return v === null ? "—" : sig(v, 4) + " s"; }, checks: ["max_rise_time"] },
    { name: "overshoot_percent", label: "overshoot", get: function (r) { return r.figures.overshoot_percent; }, fmt: function (v) { return v === null ? "—" : sig(v, 3) + " %"; }, checks: ["max_overshoot"] },
    { name: "max_back_travel", label: "back travel", get: function (r) { return r.figures.max_back_travel; }, fmt: function (v) { return v === null ? "—" : Math.abs(v) >= 1e-3 ? sig(v * 1e3, 4) + " mm" : sig(v * 1e6, 4) + " µm"; }, checks: ["max_back_travel"] },
    { name: "velocity_reversals", label: "velocity reversals", get: function (r) { return r.figures.velocity_reversals; }, fmt: function (v) { return v === null ? "—" : String(v); }, checks: ["max_reversals"] },
    { name: "phase_margin_deg", label: "phase margin", get: function (r) { return r.margins && r.margins.phase_margin_deg; }, fmt: function (v) { return v === null ? "no crossover" : sig(v, 3) + "°"; }, checks: ["min_phase_margin"], margin: true },
    { name: "gain_margin_db", label: "gain margin", get: function (r) { return r.margins && r.margins.gain_margin_db; }, fmt: function (v) { return v === null ? "no crossover" : sig(v, 3) + " dB"; }, checks: ["min_gain_margin"], margin: true },
    // the margins' reading, as ehsd study's table gives it: "closed loop stable  no"
    { name: "closed_loop_stable", label: "closed loop stable", get: function (r) { return r.margins ? r.margins.stable : undefined; }, fmt: function (v, r) { return v === null ? "—" : v ? "yes" : "no (" + rightHalf(r) + ")"; }, checks: [], raw: true },
    { name: "ramp_following_error", label: "ramp error", get: function (r) { return r.ramp_following_error; }, fmt: function (v) { return v === null ? "—" : (isFinite(v) ? sig(v * 1e3, 4) + " mm" : "∞"); }, checks: ["max_ramp_error", "max_ramp_following_error"] },
    { name: "noise_gain", label: "noise gain", get: function (r) { return r.costs && r.costs.noise_gain; }, fmt: function (v) { return v === null ? "∞" : sig(v, 3); }, cost: true, checks: ["max_noise_gain"] },
    { name: "static_stiffness", label: "stiffness", get: function (r) { return r.costs && r.costs.static_stiffness; }, fmt: function (v) { return v === null || !isFinite(v) ? "∞" : sig(v, 3) + " N/m"; }, cost: true, checks: ["min_stiffness", "min_static_stiffness"] },
    { name: "valve_peak_current", label: "peak valve current", get: function (r) { return r.costs && r.costs.valve_peak_current; }, fmt: function (v) { return v === null ? "—" : (!isFinite(v) ? "∞" : Math.abs(v) >= 1 ? sig(v, 4) + " A" : sig(v * 1e3, 4) + " mA"); }, cost: true, checks: ["max_valve_current", "max_valve_peak_current"] }
  ];

  function renderFigures(res) {
    var tbody = $("figures").querySelector("tbody");
    tbody.textContent = "";
    var checks = res.checks || {};
    var used = {};
    ROWS.forEach(function (row) {
      var raw = row.get(res);
      var v = raw === undefined ? null : (row.raw ? raw : num(raw));
      var tr = el("tr", { "data-name": row.name });
      tr.appendChild(el("td", null, row.label));
      // no costs of an unstable design: not defined ("—"), not infinite
      var undefinedCost = row.cost && !(res.costs && Object.prototype.hasOwnProperty.call(res.costs, row.name));
      var td = el("td", { "class": "r" }, undefinedCost ? "—" : row.fmt(v, res));
      if (row.margin && res.margins && res.margins.stable === false) {
        td.classList.add("moot");
        td.title = "a margin of an unstable closed loop: not a distance to instability";
      }
      if (row.name === "settling_time") td.id = "fig-settling_time";
      tr.appendChild(td);
      var key = null;
      var cands = [row.name].concat(row.checks);
      for (var i = 0; i < cands.length; i++) if (Object.prototype.hasOwnProperty.call(checks, cands[i])) { key = cands[i]; break; }
      tr.appendChild(markCell(key === null ? undefined : checks[key], key));
      if (key !== null) used[key] = true;
      if (key !== null && checks[key] === false) tr.className = "fail-row";
      tbody.appendChild(tr);
    });
    Object.keys(checks).forEach(function (k) {
      if (used[k]) return;
      var tr = el("tr", { "data-name": k });
      tr.appendChild(el("td", null, k.replace(/_/g, " ")));
      tr.appendChild(el("td", { "class": "r" }, ""));
      tr.appendChild(markCell(checks[k], k));
      tbody.appendChild(tr);
    });
    var nl = res.nonlinear && res.nonlinear.figures;
    if (nl) {
      var phys = [
        ["settling time", nl.settling_time, function (v) { return v === null ? "not settled" : sig(v, 4) + " s"; }],
        ["overshoot", nl.overshoot, function (v) { return v === null ? "—" : sig(v, 3) + " %"; }],
        ["back travel", nl.back_travel, function (v) { return v === null ? "—" : sig(v * 1e6, 4) + " µm"; }],
        ["peak current", nl.peak_current, function (v) { return v === null ? "—" : sig(v, 4) + " A"; }],
        ["command beyond I_max", nl.saturated_time, function (v) { return v === null ? "—" : sig(v, 4) + " s"; }],
        ["peak velocity", nl.peak_velocity, function (v) { return v === null ? "—" : sig(v * 1e3, 4) + " mm/s"; }]
      ];
      var head = el("tr", { "class": "subhead" });
      head.appendChild(el("td", { "colspan": "3" }, "physical drive (nonlinear)"));
      tbody.appendChild(head);
      phys.forEach(function (p) {
        var tr = el("tr", { "data-name": "nonlinear-" + p[0].replace(/ /g, "_") });
        tr.appendChild(el("td", null, p[0]));
        var cell = el("td", { "class": "r" }, p[2](p[1] === undefined ? null : num(p[1])));
        if (p[0] === "settling time") cell.id = "fig-nonlinear-settling_time";
        tr.appendChild(cell);
        tr.appendChild(el("td", null, ""));
        tbody.appendChild(tr);
      });
    }
    var f = res.figures || {};
    var verdict = $("verdict");
    var parts = [];
    if (f.stable === false) parts.push("unstable");
    else if (f.character) parts.push(f.character);
    if (f.steady_state !== undefined && f.steady_state !== null) parts.push("y_ss = " + sig(num(f.steady_state) * 1e3, 4) + " mm");
    if (res.feasible !== undefined) parts.push(res.feasible ? "meets the constraints" : "violates a constraint");
    verdict.textContent = parts.join(" · ");
    verdict.className = "verdict " + (res.feasible === false || f.stable === false ? "bad" : "ok");
  }
  function rightHalf(res) {
    var n = (res.poles || []).filter(function (p) { return num(p[0]) >= 0; }).length;
    return n + " RHP " + (n === 1 ? "pole" : "poles");
  }
  function markCell(ok, key) {
    if (ok === undefined || ok === null) return el("td", null, "");
    var td = el("td", { "class": ok ? "pass" : "fail" }, ok ? "✓" : "✗");
    td.title = (key || "") + (ok ? ": met" : ": violated");
    return td;
  }

  /* ---------- plots ---------- */
  function baseLayout(extra) {
    var l = {
      margin: { l: 64, r: 18, t: 36, b: 48 },
      font: { size: 12, family: "system-ui, DejaVu Sans, sans-serif" },
      paper_bgcolor: "#fff", plot_bgcolor: "#fff",
      legend: { orientation: "h", x: 0, y: 1.02, yanchor: "bottom", bgcolor: "rgba(255,255,255,0.7)" },
      hovermode: "closest"
    };
    for (var k in extra) l[k] = extra[k];
    return l;
  }
  function arr(a, f) { return (a || []).map(function (x) { x = num(x); return x === null ? null : f(x); }); }

  function renderStep(res) {
    var r = res.response || {};
    var t = r.t || [];
    var mm = function (x) { return x * 1e3; };
    var traces = [];
    if (r.y_uncorrected) traces.push({ x: t, y: arr(r.y_uncorrected, mm), name: "uncorrected", mode: "lines", line: { color: "#9aa3ad", width: 1.5, dash: "dot" } });
    traces.push({ x: t, y: arr(r.y, mm), name: S.nonlinear ? "design (linear)" : "design", mode: "lines", line: { color: "#1f5fbf", width: 2.2 } });
    var nl = res.nonlinear;
    if (nl && nl.t) {
      traces.push({ x: nl.t, y: arr(nl.y, mm), name: "physical drive", mode: "lines", line: { color: "#c2410c", width: 2 } });
      var tn = nl.t.length ? nl.t[nl.t.length - 1] : 0;
      if (tn > (t.length ? t[t.length - 1] : 0)) t = t.concat([tn]);
    }
    var shapes = [];
    var yss = num(res.figures && res.figures.steady_state);
    var tEnd = t.length ? t[t.length - 1] : 1;
    if (yss !== null && isFinite(yss)) {
      var w = Math.abs(yss) * S.band;
      traces.push({ x: [t[0] || 0, tEnd, tEnd, t[0] || 0, t[0] || 0], y: [mm(yss - w), mm(yss - w), mm(yss + w), mm(yss + w), mm(yss - w)],
        fill: "toself", fillcolor: "rgba(31,95,191,0.10)", line: { width: 0.8, color: "rgba(31,95,191,0.45)", dash: "dash" },
        mode: "lines", name: "±" + sig(S.band * 100, 3) + " % band", hoverinfo: "skip" });
    }
    var ts = num(res.figures && res.figures.settling_time);
    var annotations = [];
    if (ts !== null && isFinite(ts)) {
      shapes.push({ type: "line", xref: "x", yref: "paper", x0: ts, x1: ts, y0: 0, y1: 1, line: { color: "#1a7f37", width: 1, dash: "dot" } });
      annotations.push({ x: ts, y: 0.03, xref: "x", yref: "paper", text: " t_s = " + sig(ts, 4) + " s", showarrow: false, xanchor: "left", yanchor: "bottom", font: { color: "#1a7f37", size: 11 }, bgcolor: "rgba(255,255,255,0.8)" });
    }
    var drawn = (r.y || []).some(function (v) { return v !== null && isFinite(num(v)); });
    if (!drawn) annotations.push({ xref: "paper", yref: "paper", x: 0.5, y: 0.5, showarrow: false,
      text: res.figures && res.figures.stable === false ? "unstable: the design's step response diverges" : "no step response of the design",
      font: { size: 14, color: "#c62828" }, bgcolor: "rgba(255,255,255,0.85)" });
    Plotly.react("plot-step", traces, baseLayout({
      title: { text: "step response", x: 0.99, xanchor: "right", y: 0.98, font: { size: 13 } },
      xaxis: { title: { text: "t [s]" }, zeroline: false, range: [t[0] || 0, tEnd] },
      yaxis: { title: { text: "y [mm]" }, zeroline: true },
      shapes: shapes, annotations: annotations, uirevision: "step"
    }), PLOT_CONFIG);
  }

  function renderBode(res) {
    var b = res.bode || {};
    var om = b.omega || [];
    var traces = [
      { x: om, y: arr(b.magnitude_db_uncorrected, Number), name: "uncorrected", legendgroup: "u", line: { color: "#9aa3ad", dash: "dot" }, xaxis: "x", yaxis: "y" },
      { x: om, y: arr(b.magnitude_db, Number), name: "design", legendgroup: "d", line: { color: "#1f5fbf", width: 2 }, xaxis: "x", yaxis: "y" },
      { x: om, y: arr(b.phase_deg_uncorrected, Number), name: "uncorrected", legendgroup: "u", showlegend: false, line: { color: "#9aa3ad", dash: "dot" }, xaxis: "x2", yaxis: "y2" },
      { x: om, y: arr(b.phase_deg, Number), name: "design", legendgroup: "d", showlegend: false, line: { color: "#1f5fbf", width: 2 }, xaxis: "x2", yaxis: "y2" }
    ];
    traces.forEach(function (tr) { tr.mode = "lines"; });
    Plotly.react("plot-bode", traces, baseLayout({
      title: { text: "open loop", x: 0.99, xanchor: "right", y: 0.98, font: { size: 13 } },
      xaxis: { type: "log", anchor: "y", showticklabels: false, domain: [0, 1] },
      yaxis: { title: { text: "|L| [dB]" }, domain: [0.54, 1] },
      xaxis2: { type: "log", anchor: "y2", matches: "x", title: { text: "ω [rad/s]" }, domain: [0, 1] },
      yaxis2: { title: { text: "∠L [deg]" }, domain: [0, 0.46] },
      shapes: [
        { type: "line", xref: "paper", yref: "y", x0: 0, x1: 1, y0: 0, y1: 0, line: { color: "#888", width: 1 } },
        { type: "line", xref: "paper", yref: "y2", x0: 0, x1: 1, y0: -180, y1: -180, line: { color: "#c62828", width: 1, dash: "dot" } }
      ],
      uirevision: "bode"
    }), PLOT_CONFIG);
  }

  function renderPoles(res) {
    var p = res.poles || [];
    var re = p.map(function (z) { return num(z[0]); });
    var im = p.map(function (z) { return num(z[1]); });
    // keep the imaginary axis in view, and the markers off the plot's edges
    var fin = function (a) { return a.filter(function (v) { return v !== null && isFinite(v); }); };
    var rr = fin(re).concat([0]), ii = fin(im).concat([0]);
    var x0 = Math.min.apply(null, rr), x1 = Math.max.apply(null, rr);
    var ym = Math.max.apply(null, ii.map(Math.abs)) || 1;
    var px = 0.08 * ((x1 - x0) || 1);
    var xrange = [x0 - px, x1 + px], yrange = [-ym * 1.12, ym * 1.12];
    Plotly.react("plot-poles", [{
      x: re, y: im, mode: "markers", name: "closed-loop poles",
      marker: { symbol: "x", size: 11, color: "#1f5fbf", line: { width: 2, color: "#1f5fbf" } },
      hovertemplate: "%{x:.4g} %{y:+.4g} j<extra></extra>"
    }], baseLayout({
      title: { text: "closed-loop poles", x: 0.99, xanchor: "right", y: 0.98, font: { size: 13 } },
      xaxis: { title: { text: "Re [1/s]" }, zeroline: true, zerolinecolor: "#c62828", zerolinewidth: 1.5, range: xrange },
      yaxis: { title: { text: "Im [rad/s]" }, zeroline: true, zerolinecolor: "#888", range: yrange },
      showlegend: false, uirevision: "poles"
    }), PLOT_CONFIG);
  }

  /* ---------- the (k, T) map ---------- */
  var mapTimer = null, mapCtl = null, mapSeq = 0, mapState = "";
  function isPD() { return !!PD_KINDS[S.kind]; }
  function mapStatus() { return mapState ? " · " + mapState : ""; }
  function mapBody() {
    var b = { drive: Object.assign({}, S.drive), T_in: S.kind === "real-pd" ? (num(S.params.T_in) || 0) : 0,
      step: S.step, band: S.band, reversal_tol: S.reversal };
    if (S.setup.physical) { delete b.drive; b.physical = Object.assign({}, S.physical); }
    return b;
  }
  function mapChanged() {
    if (!isPD()) return;
    var key = JSON.stringify(mapBody());
    if (key === S.mapKey && S.mapData) return;
    S.mapDirty = true;
    if (S.tab === "map") scheduleMap();
  }
  function scheduleMap() {
    if (mapTimer) clearTimeout(mapTimer);
    mapTimer = setTimeout(runMap, 600);
  }
  function runMap() {
    mapTimer = null;
    if (!isPD()) return;
    var body = mapBody();
    var key = JSON.stringify(body);
    if (key === S.mapKey && S.mapData && !S.mapDirty) return;
    if (mapCtl) mapCtl.abort();
    var ctl = new AbortController();
    mapCtl = ctl;
    var seq = ++mapSeq;
    mapState = "computing the (k, T) map…";
    $("plot-map").classList.add("stale");
    status((statusBase || "") + mapStatus());
    post("/api/map", body, ctl.signal).then(function (res) {
      if (seq !== mapSeq || res.superseded) return;
      mapCtl = null;
      S.mapKey = key; S.mapData = res; S.mapDirty = false;
      $("plot-map").classList.remove("stale");
      mapState = "map " + (res.ms !== undefined ? sig(num(res.ms), 3) + " ms" : "done") + (res.cached ? " (cached)" : "");
      status((statusBase || "") + mapStatus());
      try { renderMap(); } catch (e) { reportError("map", e); }
    }).catch(function (e) {
      if (isAbort(e) || seq !== mapSeq) return;
      mapCtl = null;
      mapState = "";
      $("plot-map").classList.remove("stale");
      status("map: " + e.message, true);
    });
  }
  function geometric(a) {
    if (!a || a.length < 3) return false;
    for (var i = 0; i < a.length; i++) if (!(a[i] > 0)) return false;
    var r1 = a[1] / a[0], r2 = a[a.length - 1] / a[a.length - 2];
    var d1 = a[1] - a[0], d2 = a[a.length - 1] - a[a.length - 2];
    return Math.abs(r1 - r2) / r1 < Math.abs(d1 - d2) / Math.abs(d1 || 1) || a[a.length - 1] / a[0] > 100;
  }
  function even(a) {
    if (!a || a.length < 3) return false;
    var d = (a[a.length - 1] - a[0]) / (a.length - 1);
    for (var i = 1; i < a.length; i++) if (Math.abs(a[i] - a[i - 1] - d) > 1e-6 * Math.abs(d)) return false;
    return d !== 0;
  }
  function charScale() {
    var cs = [];
    for (var i = 0; i < 5; i++) { cs.push([i / 5, CHAR_COLOURS[i]]); cs.push([(i + 1) / 5, CHAR_COLOURS[i]]); }
    return cs;
  }
  // the design's ring on the map, a draggable shape (data coordinates; its size is even in
  // the axis' own scale, linear or log)
  function toAx(v, log) { return log ? Math.log10(v) : v; }
  function fromAx(v, log) { return log ? Math.pow(10, v) : v; }
  function designShape(k, T) {
    var a = { xlog: S.mapXLog, ylog: S.mapYLog };
    var xr = S.mapXRange, yr = S.mapYRange;
    var fl = $("plot-map")._fullLayout;
    var fx = 0.012, fy = 0.03;       // about 10 px on a plot of 840 x 350 px
    if (fl && fl.xaxis && fl.xaxis._length > 0 && fl.yaxis && fl.yaxis._length > 0) {
      fx = 10 / fl.xaxis._length; fy = 10 / fl.yaxis._length;
    }
    var dx = fx * Math.abs(toAx(xr[1], a.xlog) - toAx(xr[0], a.xlog));
    var dy = fy * Math.abs(toAx(yr[1], a.ylog) - toAx(yr[0], a.ylog));
    var cx = toAx(k, a.xlog), cy = toAx(T, a.ylog);
    return {
      type: "circle", editable: true, xref: "x", yref: "y",
      x0: fromAx(cx - dx, a.xlog), x1: fromAx(cx + dx, a.xlog),
      y0: fromAx(cy - dy, a.ylog), y1: fromAx(cy + dy, a.ylog),
      line: { color: "#111", width: 2.5 }, fillcolor: "rgba(255,255,255,0.35)"
    };
  }
  function renderMap() {
    var m = S.mapData;
    if (!m || !isPD()) return;
    var k = m.k.map(num), T = m.T.map(num);
    var logk = geometric(k), logT = geometric(T);
    var names = m.character.map(function (row) { return row.map(function (c) { return CHARACTERS[c] || String(c); }); });
    var st = m.settling_time || null;
    var traces = [{
      type: "heatmap", x: k, y: T, z: m.character, zmin: -0.5, zmax: 4.5, colorscale: charScale(),
      text: names, customdata: st, name: "character",
      hovertemplate: "k = %{x:.4g}<br>T = %{y:.4g} s<br>%{text}" + (st ? "<br>t_s = %{customdata:.4g} s" : "") + "<extra></extra>",
      showscale: false, showlegend: false,
      // on an even linear grid: plotly's image, made crisp by app.css (plotly's own way sets
      // a style attribute, which the CSP forbids); else plotly draws every cell
      zsmooth: !logk && !logT && even(k) && even(T) ? "fast" : false
    }];
    // the legend of the codes: plotly's colorbar sets a style attribute, which the CSP forbids
    CHARACTERS.forEach(function (c, i) {
      traces.push({ type: "scatter", mode: "markers", x: [null], y: [null], name: c, hoverinfo: "skip",
        marker: { symbol: "square", size: 12, color: CHAR_COLOURS[i] } });
    });
    if (m.boundary) traces.push({
      type: "scatter", mode: "lines", x: k, y: m.boundary.map(num), name: "stability boundary T*(k)",
      line: { color: "#111", width: 2.5 }, connectgaps: false, hovertemplate: "T* = %{y:.4g} s at k = %{x:.4g}<extra></extra>"
    });
    var dk = num(S.params.k), dT = num(S.params.T);
    traces.push({
      type: "scatter", mode: "markers", x: [dk], y: [dT], name: "design",
      marker: { symbol: "x", size: 10, color: "#111", line: { width: 2, color: "#fff" } },
      hovertemplate: "design k = %{x:.4g}, T = %{y:.4g} s<extra></extra>"
    });
    var kr = [Math.min.apply(null, k), Math.max.apply(null, k)];
    var Tr = [Math.min.apply(null, T), Math.max.apply(null, T)];
    // the axes span the grid's cells (a design outside does not stretch the map)
    var ax = function (log, r, a) {
      if (!log) {
        var h = a.length > 1 ? 0.5 * (r[1] - r[0]) / (a.length - 1) : 0.5;
        return { type: "linear", range: [r[0] - h, r[1] + h], autorange: false };
      }
      return { type: "log", range: [Math.log10(r[0]), Math.log10(r[1])], autorange: false };
    };
    var xa = ax(logk, kr, k), ya = ax(logT, Tr, T);
    S.mapXLog = logk; S.mapYLog = logT; S.mapXRange = kr; S.mapYRange = Tr;
    if (logk) xa.dtick = "D2";
    if (logT) ya.dtick = "D2";
    xa.title = { text: "k" }; ya.title = { text: "T [s]" };
    xa.showgrid = false; ya.showgrid = false;
    Plotly.react("plot-map", traces, baseLayout({
      title: { text: "character of the step over (k, T)" + (S.kind === "real-pd" ? ", T_in = " + sig(num(S.params.T_in) || 0, 3) + " s" : "") + " — click or drag to move the design", x: 0.01, xanchor: "left", y: 0.98, font: { size: 13 } },
      xaxis: xa, yaxis: ya,
      legend: { orientation: "v", x: 1.01, xanchor: "left", y: 1, yanchor: "top", bgcolor: "rgba(255,255,255,0.7)" },
      margin: { l: 64, r: 18, t: 40, b: 48 },
      shapes: [designShape(dk, dT)],
      annotations: outsideNote(dk, dT, kr, Tr),
      uirevision: "map"
    }), Object.assign({}, PLOT_CONFIG, { edits: { shapePosition: true } })).then(function () {
      // the ring's size in pixels needs the axes' lengths, known once drawn
      var gd = $("plot-map");
      if (gd._fullLayout && gd._fullLayout.shapes && gd._fullLayout.shapes.length)
        Plotly.relayout(gd, { shapes: [designShape(num(S.params.k), num(S.params.T))] });
    });
    bindMapEvents();
  }
  function outsideNote(k, T, kr, Tr) {
    if (k >= kr[0] && k <= kr[1] && T >= Tr[0] && T <= Tr[1]) return [];
    return [{ xref: "paper", yref: "paper", x: 0.99, y: 0.02, xanchor: "right", yanchor: "bottom", showarrow: false,
      text: "the design (k = " + sig(k, 4) + ", T = " + sig(T, 4) + " s) is outside the map",
      bgcolor: "rgba(255,255,255,0.85)", bordercolor: "#888", borderwidth: 1, font: { size: 12 } }];
  }
  function updateMapMarker() {
    var gd = $("plot-map");
    if (!S.mapData || !gd.data || !isPD()) return;
    var dk = num(S.params.k), dT = num(S.params.T);
    var idx = gd.data.length - 1;
    Plotly.restyle(gd, { x: [[dk]], y: [[dT]] }, [idx]);
    Plotly.relayout(gd, { shapes: [designShape(dk, dT)], annotations: outsideNote(dk, dT, S.mapXRange, S.mapYRange) });
  }
  var mapBound = false;
  function bindMapEvents() {
    if (mapBound) return;
    var gd = $("plot-map");
    if (!gd.on) return;
    mapBound = true;
    gd.on("plotly_click", function (ev) {
      if (!ev || !ev.points || !ev.points.length) return;
      var k = null, T = null;
      try {
        var fl = gd._fullLayout, xa = fl.xaxis, ya = fl.yaxis;
        var box = gd.getBoundingClientRect();
        if (ev.event && xa && ya && xa.p2d && ya.p2d) {
          k = xa.p2d(ev.event.clientX - box.left - xa._offset);
          T = ya.p2d(ev.event.clientY - box.top - ya._offset);
        }
      } catch (e) { k = null; T = null; }
      if (!(k > 0) || !(T > 0) || !isFinite(k) || !isFinite(T)) { k = num(ev.points[0].x); T = num(ev.points[0].y); }
      moveDesign(k, T);
    });
    gd.on("plotly_relayout", function (ev) {
      if (!ev || ev["shapes[0].x0"] === undefined) return;
      var cx = (toAx(num(ev["shapes[0].x0"]), S.mapXLog) + toAx(num(ev["shapes[0].x1"]), S.mapXLog)) / 2;
      var cy = (toAx(num(ev["shapes[0].y0"]), S.mapYLog) + toAx(num(ev["shapes[0].y1"]), S.mapYLog)) / 2;
      var k = fromAx(cx, S.mapXLog), T = fromAx(cy, S.mapYLog);
      if (isFinite(k) && isFinite(T) && k > 0 && T > 0) moveDesign(k, T);
    });
  }
  function moveDesign(k, T) {
    k = Number(k.toPrecision(4)); T = Number(T.toPrecision(4));
    S.params.k = k; S.params.T = T;
    if (S.controls["param-k"]) S.controls["param-k"].set(k);
    if (S.controls["param-T"]) S.controls["param-T"].set(T);
    S.perKind[S.kind] = Object.assign({}, S.params);
    scheduleDesign();
  }

  /* ---------- tabs ---------- */
  function updateMapTab() {
    var pd = isPD();
    $("tab-map").disabled = !pd;
    $("map-note").textContent = pd ? "" : "the (k, T) map is for the PD links (real-pd, ideal-pd) only";
    if (!pd && S.tab === "map") showTab("bode");
  }
  function showTab(name) {
    S.tab = name;
    ["map", "bode", "poles"].forEach(function (n) {
      $("tab-" + n).classList.toggle("active", n === name);
      $("tab-" + n).setAttribute("aria-selected", n === name ? "true" : "false");
      $("plot-" + n).classList.toggle("hidden", n !== name);
    });
    if (name === "map") {
      if (S.mapDirty || !S.mapData || S.mapKey !== JSON.stringify(mapBody())) { S.mapDirty = true; scheduleMap(); }
      else { renderMap(); }
    }
    if (S.last) {
      if (name === "bode") renderBode(S.last);
      if (name === "poles") renderPoles(S.last);
    }
    var gd = $("plot-" + name);
    if (gd && gd.data) Plotly.Plots.resize(gd);
  }

  /* ---------- Tune, Choose, Export ---------- */
  function setBusy(on, what) {
    S.busy = on;
    $("progress").classList.toggle("hidden", !on);
    ["tune", "choose", "export"].forEach(function (id) { $(id).disabled = on; });
    if (on) status(what);
  }
  function tune() {
    if (S.busy) return;
    setBusy(true, "tuning the " + S.kind + " link…");
    var body = designBody();
    var t0 = performance.now();
    post("/api/tune", body).then(function (res) {
      setBusy(false);
      if (res.superseded) return;
      if (res.link) setParams(res.link);
      statusBase = "tuned in " + Math.round(performance.now() - t0) + " ms: " + (res.feasible ? "feasible" : "no feasible design found");
      status(statusBase);
      scheduleDesign();
    }).catch(function (e) {
      setBusy(false);
      status("tune: " + e.message, true);
    });
  }
  function linkText(link) {
    return Object.keys(link).filter(function (k) { return k !== "type"; }).map(function (k) {
      var v = num(link[k]); return k + " = " + (v === null ? String(link[k]) : sig(v, 4));
    }).join(", ");
  }
  function choose() {
    if (S.busy) return;
    setBusy(true, "tuning every kind of correction…");
    var body = designBody();
    delete body.link;
    delete body.nonlinear;   // the choice ranks the linear designs
    var t0 = performance.now();
    post("/api/choose", body).then(function (res) {
      setBusy(false);
      if (res.superseded) return;
      var rows = res.ranking || [];
      var tbody = $("ranking").querySelector("tbody");
      tbody.textContent = "";
      rows.forEach(function (r, i) {
        var link = r.link || { type: r.kind };
        var tr = el("tr", { "data-index": String(i), "data-kind": r.kind || link.type || "" });
        tr.title = "load this design";
        tr.appendChild(el("td", null, String(i + 1)));
        var kind = r.kind || link.type;
        tr.appendChild(el("td", { "class": "kind" }, kind));
        tr.appendChild(el("td", { "class": "params" }, linkText(link)));
        var ts = r.metrics ? num(r.metrics.settling_time) : null;
        tr.appendChild(el("td", { "class": "r" }, ts === null ? "—" : sig(ts, 4) + " s"));
        tr.appendChild(el("td", { "class": r.feasible ? "pass" : "fail" }, r.feasible ? "✓" : "✗"));
        tr.addEventListener("click", function () {
          if (!link.type) link.type = kind;
          if (!S.setup.kinds[link.type]) { status("unknown kind " + link.type, true); return; }
          setParams(link);
          markRanking(tr);
          scheduleDesign();
        });
        tbody.appendChild(tr);
      });
      showRecommendation(res.recommendation || "");
      $("ranking-box").classList.remove("hidden");
      statusBase = "ranked " + rows.length + " kinds in " + Math.round(performance.now() - t0) + " ms (click a row to load it)";
      status(statusBase);
    }).catch(function (e) {
      setBusy(false);
      status("choose: " + e.message, true);
    });
  }
  function showRecommendation(text) {
    var box = $("recommendation");
    box.textContent = "";
    if (!text) return;
    var cut = text.search(/\.\s+(?=[A-Z])/);
    var first = cut > 0 ? text.slice(0, cut + 1) : text;
    var rest = cut > 0 ? text.slice(cut + 1).trim() : "";
    if (!rest) { box.textContent = first; return; }
    var d = el("details");
    d.appendChild(el("summary", null, first));
    d.appendChild(el("p", null, rest));
    box.appendChild(d);
  }
  function markRanking(tr) {
    var rows = $("ranking").querySelectorAll("tbody tr");
    for (var i = 0; i < rows.length; i++) rows[i].classList.toggle("current", rows[i] === tr);
  }
  function download(name, text, type) {
    var blob = new Blob([text], { type: type });
    var url = URL.createObjectURL(blob);
    var a = document.createElement("a");
    a.href = url; a.download = name;
    a.className = "hidden";
    document.body.appendChild(a);
    a.click();
    setTimeout(function () { URL.revokeObjectURL(url); a.remove(); }, 1500);
  }
  function exportFiles() {
    if (S.busy) return;
    setBusy(true, "exporting…");
    post("/api/export", designBody()).then(function (res) {
      setBusy(false);
      if (res.superseded) return;
      download("design.toml", res.toml || "", "application/toml");
      setTimeout(function () { download("figures.json", res.json || "", "application/json"); }, 250);
      setTimeout(function () { download("response.csv", res.csv || "", "text/csv"); }, 500);
      status("exported design.toml, figures.json, response.csv");
    }).catch(function (e) {
      setBusy(false);
      status("export: " + e.message, true);
    });
  }

  /* ---------- start ---------- */
  function start(setup) {
    S.setup = setup;
    S.step = num(setup.step) !== null ? num(setup.step) : 27;
    S.band = num(setup.band) !== null ? num(setup.band) : 0.02;
    S.reversal = num(setup.reversal_tol) !== null ? num(setup.reversal_tol) : 1e-6;
    Object.keys(setup.drive).forEach(function (n) { S.drive[n] = num(setup.drive[n].value); });
    var sel = $("kind");
    Object.keys(setup.kinds).forEach(function (k) {
      var o = el("option", { value: k }, k + (setup.kinds[k].title ? " — " + setup.kinds[k].title : ""));
      sel.appendChild(o);
    });
    var kind = setup.link && setup.kinds[setup.link.type] ? setup.link.type : Object.keys(setup.kinds)[0];
    sel.addEventListener("change", function () {
      setKind(sel.value);
      scheduleDesign();
    });
    buildDrive();
    if (setup.physical && setup.physical_parameters) {
      Object.keys(setup.physical_parameters).forEach(function (n) {
        S.physical[n] = num(setup.physical_parameters[n].value);
      });
      buildPhysical();
      $("physical").classList.remove("hidden");
      $("drive").classList.add("hidden");   // the linear parameters follow from the physical
    }
    bindInputs();
    S.kind = kind;
    setKind(kind);
    $("tab-map").addEventListener("click", function () { if (!this.disabled) showTab("map"); });
    $("tab-bode").addEventListener("click", function () { showTab("bode"); });
    $("tab-poles").addEventListener("click", function () { showTab("poles"); });
    $("tune").addEventListener("click", tune);
    $("choose").addEventListener("click", choose);
    $("export").addEventListener("click", exportFiles);
    showTab(isPD() ? "map" : "bode");
    runDesign();
  }

  function boot() {
    if (typeof Plotly === "undefined") { status("plotly.min.js did not load", true); return; }
    fetch("/api/setup").then(function (r) {
      return r.json().then(function (d) {
        if (!r.ok) throw new Error(d && d.error ? d.error : "HTTP " + r.status);
        return d;
      });
    }).then(start).catch(function (e) { status("setup: " + e.message, true); });
  }
  if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", boot);
  else boot();
})();
