// Stand-ins for what the page scripts get from a browser: a clock whose timers run only when
// a test moves time on, elements, an event stream, Plotly and a scripted server.
// Not a test file itself (node's runner picks *.test.js).
"use strict";

/** Let promise callbacks waiting now run. */
function settle() {
  return new Promise((resolve) => setImmediate(resolve));
}

/** A clock whose timers run only when the test moves time forward (advance). */
function fakeClock(start = 0) {
  let t = start;
  let timers = [];
  let nextId = 1;
  const add = (fn, ms, every) => {
    const id = nextId++;
    timers.push({ id, at: t + ms, fn, every });
    return id;
  };
  const clear = (id) => {
    timers = timers.filter((timer) => timer.id !== id);
  };
  return {
    now: () => t,
    setTimeout: (fn, ms) => add(fn, ms, null),
    clearTimeout: clear,
    setInterval: (fn, ms) => add(fn, ms, ms),
    clearInterval: clear,
    /** The timers due, as [{at, every}] sorted by time. */
    pending: () => timers.map(({ at, every }) => ({ at, every })).sort((a, b) => a.at - b.at),
    async advance(ms) {
      const end = t + ms;
      for (;;) {
        timers.sort((a, b) => a.at - b.at || a.id - b.id);
        const next = timers[0];
        if (!next || next.at > end) break;
        t = next.at;
        if (next.every) next.at += next.every;
        else timers.shift();
        next.fn();
        await settle();
      }
      t = end;
      await settle();
    },
  };
}

/** An element with the properties and methods the page scripts use. */
function fakeElement(tag = "div") {
  const listeners = {};
  const attributes = {};
  const element = {
    tagName: tag.toUpperCase(),
    children: [],
    className: "",
    title: "",
    type: "",
    hidden: false,
    disabled: false,
    checked: false,
    focused: false,
    get firstChild() {
      return this.children[0] || null;
    },
    appendChild(child) {
      this.children.push(child);
      return child;
    },
    addEventListener(name, fn) {
      (listeners[name] = listeners[name] || []).push(fn);
    },
    /** Call the listeners of name, as the browser would. */
    dispatch(name, event = {}) {
      (listeners[name] || []).forEach((fn) => fn(event));
    },
    setAttribute(name, value) {
      attributes[name] = String(value);
    },
    removeAttribute(name) {
      delete attributes[name];
    },
    getAttribute(name) {
      return name in attributes ? attributes[name] : null;
    },
    focus() {
      this.focused = true;
    },
  };
  // Setting the text replaces the children, as in a browser.
  let text = "";
  Object.defineProperty(element, "textContent", {
    get: () => (element.children.length ? element.children.map((c) => c.textContent).join("") : text),
    set: (value) => {
      text = String(value);
      element.children = [];
    },
  });
  return element;
}

/** A document that makes fake elements. */
function fakeDocument() {
  return { createElement: (tag) => fakeElement(tag) };
}

/** A <dialog>: showModal and close, or neither (an old browser) when modal is false. */
function fakeDialog(modal = true) {
  const dialog = fakeElement("dialog");
  dialog.open = false;
  if (modal) {
    dialog.showModal = () => {
      dialog.open = true;
    };
    dialog.close = () => {
      dialog.open = false;
      dialog.dispatch("close");
    };
  }
  return dialog;
}

/** An EventSource class whose streams the test drives; FakeEventSource.opened lists them. */
function fakeEventSourceClass() {
  class FakeEventSource {
    constructor(url) {
      this.url = url;
      this.readyState = FakeEventSource.OPEN;
      this.listeners = {};
      this.closed = false;
      this.onerror = null;
      FakeEventSource.opened.push(this);
    }
    addEventListener(name, fn) {
      (this.listeners[name] = this.listeners[name] || []).push(fn);
    }
    close() {
      this.closed = true;
      this.readyState = FakeEventSource.CLOSED;
    }
    /** Deliver an event of type name; data is sent as JSON unless it is a string. */
    emit(name, data) {
      const text = typeof data === "string" ? data : JSON.stringify(data);
      (this.listeners[name] || []).forEach((fn) => fn({ data: text }));
    }
    /** The connection failed: CONNECTING while the browser retries, CLOSED for good. */
    fail(readyState) {
      this.readyState = readyState;
      if (this.onerror) this.onerror({});
    }
  }
  FakeEventSource.CONNECTING = 0;
  FakeEventSource.OPEN = 1;
  FakeEventSource.CLOSED = 2;
  FakeEventSource.opened = [];
  return FakeEventSource;
}

/** Plotly's calls that plot.js makes, kept on the element as Plotly keeps them (element.data). */
function fakePlotly() {
  const calls = [];
  return {
    calls,
    newPlot(element, traces, layout) {
      calls.push({ name: "newPlot" });
      element.data = traces.map((trace) => ({ ...trace, x: trace.x.slice(), y: trace.y.slice() }));
      element.layout = layout;
    },
    addTraces(element, trace) {
      calls.push({ name: "addTraces" });
      element.data.push({ ...trace, x: trace.x.slice(), y: trace.y.slice() });
    },
    extendTraces(element, update, indices) {
      calls.push({ name: "extendTraces", indices: indices.slice(), points: update.x.map((xs) => xs.length) });
      indices.forEach((index, i) => {
        element.data[index].x.push(...update.x[i]);
        element.data[index].y.push(...update.y[i]);
      });
    },
    restyle(element, style, indices) {
      calls.push({ name: "restyle", style, indices });
      indices.forEach((index) => Object.assign(element.data[index], style));
    },
    relayout(element, update) {
      calls.push({ name: "relayout", update });
    },
  };
}

/**
 * A request function (page.js's shape) answering from a script of {status, body} in order;
 * once the script is done it answers fallback. requests lists what was asked.
 */
function scriptedRequest(script = [], fallback = { status: 200, body: {} }) {
  const requests = [];
  const request = async (method, url, body) => {
    requests.push({ method, url, body });
    return script.length ? script.shift() : fallback;
  };
  return { request, requests };
}

/** A saver (saver.js's shape) whose flush resolves with outcome; it records close and drop. */
function fakeSaver(outcome = { ok: true, state: "saved", seq: 7, message: "" }) {
  const saver = {
    flushes: 0,
    closed: false,
    dropped: false,
    outcome,
    flush: async () => {
      saver.flushes += 1;
      return saver.outcome;
    },
    seq: () => saver.outcome.seq,
    close: () => {
      saver.closed = true;
    },
    dropLocalCopy: () => {
      saver.dropped = true;
    },
  };
  return saver;
}

module.exports = {
  settle,
  fakeClock,
  fakeElement,
  fakeDocument,
  fakeDialog,
  fakeEventSourceClass,
  fakePlotly,
  scriptedRequest,
  fakeSaver,
};
