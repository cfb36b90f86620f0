#!/usr/bin/env python3
"""The scripted typist of deploy/console-typist.sh, and its report.

  console_typist.py type --socket S --target T --episodes N --out DIR [--timeout S]
      Reads the atena-console screen in tmux (capture-pane -e: the ANSI attributes are part of
      what a person sees; the instruction's highlighted words are bold+underlined) and types keys
      like a person would: Enter on the selected episode, read the detail, s or f, repeat until N
      decisions. Writes DIR/decisions.json and DIR/screens.txt (every detail screen it decided on).
  console_typist.py report --decisions F --eval F --out F
      Scores the decisions against atena-eval --per-episode and writes the report JSON.

The rule sees only the screen: success iff the instruction's goal (its last sentence) contains a
highlighted word, i.e. a word naming an object visible at the stop. On the old view (no evidence,
no highlight) the same rule never fires: it always says failure.
"""
import argparse
import json
import re
import statistics
import subprocess
import sys
import time

SGR = re.compile(r"\x1b\[([0-9;:]*)m")
OTHER_ESC = re.compile(r"\x1b(\[[0-9;?]*[A-Za-z]|\][^\x07]*\x07|[()][0-9A-Za-z]|.)")
DETAIL_HEAD = re.compile(r"^(\S+)  \(agent (\S+), scan (\S+), weights v(\d+)\)")
STATUS = re.compile(r"queue (\d+) \| pending (\d+) \| waiting (\d+) \| confirmed (\d+)")


class Cell:
    __slots__ = ("ch", "bold", "under", "rev")

    def __init__(self, ch, bold, under, rev):
        self.ch, self.bold, self.under, self.rev = ch, bold, under, rev


def parse_line(raw, state):
    """One captured row as cells with their attributes; `state` carries SGR across rows (tmux
    does not repeat attributes at the start of each row)."""
    cells = []
    i = 0
    while i < len(raw):
        if raw[i] == "\x1b":
            m = SGR.match(raw, i)
            if m:
                codes = [c for c in re.split("[;:]", m.group(1))] or ["0"]
                k = 0
                while k < len(codes):
                    c = int(codes[k]) if codes[k] else 0
                    if c == 0:
                        state.update(bold=False, under=False, rev=False)
                    elif c == 1:
                        state["bold"] = True
                    elif c == 4:
                        state["under"] = True
                    elif c == 7:
                        state["rev"] = True
                    elif c == 22:
                        state["bold"] = False
                    elif c == 24:
                        state["under"] = False
                    elif c == 27:
                        state["rev"] = False
                    elif c in (38, 48, 58):  # extended colours: skip their arguments
                        k += 2 if k + 1 < len(codes) and codes[k + 1] == "5" else 4
                    k += 1
                i = m.end()
                continue
            m = OTHER_ESC.match(raw, i)
            i = m.end() if m else i + 1
            continue
        cells.append(Cell(raw[i], state["bold"], state["under"], state["rev"]))
        i += 1
    return cells


class Screen:
    def __init__(self, raw_text):
        state = dict(bold=False, under=False, rev=False)
        self.rows = [parse_line(r, state) for r in raw_text.split("\n")]
        self.text = ["".join(c.ch for c in r) for r in self.rows]
        self.raw = raw_text

    def status(self):
        for t in reversed(self.text):
            m = STATUS.search(t)
            if m:
                return dict(queue=int(m.group(1)), pending=int(m.group(2)), waiting=int(m.group(3)),
                            confirmed=int(m.group(4)))
        return None

    def detail(self):
        """(instr_id, instruction text, highlighted char positions) when the detail view is up."""
        if not self.text:
            return None
        m = DETAIL_HEAD.match(self.text[0])
        if not m:
            return None
        text, marks, complete = "", [], False
        for row, t in zip(self.rows[1:], self.text[1:]):
            if t.startswith(" confidence per step:"):
                complete = True
                break
            # Wrapped lines start at column 1; the wrap dropped the space at the break.
            cells = row[1:]
            while cells and cells[-1].ch == " " and not cells[-1].under:
                cells = cells[:-1]
            if text:
                text += " "
                marks.append(False)
            for c in cells:
                text += c.ch
                marks.append(c.bold and c.under)
        # A frame captured while ncurses was still writing it can hold the new header above the
        # old queue rows: without the row after the instruction it is not a detail view yet.
        if not complete:
            return None
        return m.group(1), text, marks

    def selected(self):
        """The queue row marked '>' (its instr_id), when the queue view is up."""
        if not self.text or not self.text[0].lstrip().startswith("episode"):
            return None
        for t in self.text[1:]:
            if t.startswith(">"):
                parts = t[1:].split()
                return parts[0] if parts else None
        return None

    def message(self):
        return self.text[-2] if len(self.text) >= 2 else ""


def goal_start(text):
    """Index where the last sentence begins."""
    body = text.rstrip().rstrip(".!?").rstrip()
    cut = max(body.rfind("."), body.rfind("!"), body.rfind("?"))
    return cut + 1 if cut >= 0 else 0


def decide(text, marks):
    g = goal_start(text)
    words = []
    w = ""
    for ch, mk in zip(text[g:], marks[g:]):
        if mk and ch.strip():
            w += ch
        elif w:
            words.append(w)
            w = ""
    if w:
        words.append(w)
    return bool(words), words, text[g:].strip()


class Tmux:
    def __init__(self, socket, target):
        self.base = ["tmux", "-L", socket]
        self.target = target

    def capture(self):
        out = subprocess.run(self.base + ["capture-pane", "-p", "-e", "-t", self.target],
                             check=True, capture_output=True, text=True).stdout
        return Screen(out.rstrip("\n"))

    def stable(self):
        """A frame read twice alike."""
        prev = self.capture()
        while True:
            s = self.capture()
            if s.raw == prev.raw:
                return s
            prev = s

    def keys(self, *k):
        subprocess.run(self.base + ["send-keys", "-t", self.target] + list(k), check=True)


def wait_for(tmux, pred, timeout):
    """The first frame for which pred holds, read twice alike (a person does not read a screen
    while it is being drawn)."""
    end = time.monotonic() + timeout
    prev = None
    while True:
        s = tmux.capture()
        v = pred(s)
        if v and prev is not None and prev.raw == s.raw:
            return s, v
        prev = s if v else None
        if time.monotonic() > end:
            return s, None
        time.sleep(0.02)


def cmd_type(a):
    tmux = Tmux(a.socket, a.target)
    decisions, busy = {}, []
    screens = open(f"{a.out}/screens.txt", "w")
    start = time.monotonic()
    last_progress = start
    first_seen = {}  # instr_id -> wall time it first showed as the selected row
    while len(decisions) < a.episodes:
        now = time.monotonic()
        if now - last_progress > a.timeout:
            print(f"typist: no new episode on the screen for {a.timeout:.0f} s after "
                  f"{len(decisions)} decisions", file=sys.stderr)
            return 1
        s = tmux.stable()
        sel = s.selected()
        if sel is None:
            if s.detail():  # a detail left open (should not happen): back to the queue
                tmux.keys("Escape")
            time.sleep(0.05)
            continue
        if sel in decisions:  # the desk has not taken the last decision off the queue yet
            time.sleep(0.02)
            continue
        first_seen.setdefault(sel, time.time())
        t0 = time.monotonic()
        tmux.keys("Enter")
        s, d = wait_for(tmux, lambda x: (x.detail() or (None,))[0] == sel and x.detail(), 10)
        if not d:
            print(f"typist: Enter on {sel} did not show its detail within 10 s", file=sys.stderr)
            print(s.raw, file=sys.stderr)
            return 1
        instr_id, text, marks = d
        success, words, goal = decide(text, marks)
        screens.write(f"===== {instr_id}: {'s' if success else 'f'} (goal: {goal!r}, highlighted in it: "
                      f"{words})\n" + "\n".join(s.text) + "\n")
        tmux.keys("s" if success else "f")
        verdict = "success" if success else "failure"
        s, ok = wait_for(tmux, lambda x: f"{instr_id}: {verdict}" in x.message() and x.detail() is None, 10)
        if not ok:
            print(f"typist: '{verdict}' on {instr_id} was not acknowledged on the screen", file=sys.stderr)
            print(s.raw, file=sys.stderr)
            return 1
        t1 = time.monotonic()
        busy.append(t1 - t0)
        decisions[instr_id] = dict(success=success, goal=goal, highlighted_in_goal=words,
                                   any_highlight=any(marks), seconds=round(t1 - t0, 4))
        last_progress = t1
    wall = time.monotonic() - start
    # Let every decision reach the learner (grace, send, LabelAck) before the console is quit.
    s, st = wait_for(tmux, lambda x: (x.status() or {}).get("confirmed", -1) >= len(decisions) and
                     x.status()["pending"] == 0 and x.status()["waiting"] == 0 and x.status(), 60)
    json.dump(dict(decisions=decisions, wall_s=wall, decision_s=busy,
                   confirmed_status=st, first_seen_unix=first_seen),
              open(f"{a.out}/decisions.json", "w"), indent=1)
    if not st:
        print("typist: the console did not show every decision confirmed within 60 s", file=sys.stderr)
        print(s.raw, file=sys.stderr)
        return 1
    return 0


def cmd_appear(a):
    """Answers (f, at once) the next `a.count` requests of agent `a.agent`, a sync agent: its next
    episode, hence its next request, follows only the update our label caused. Prints, per
    request after the first, the ms from our key to the next request's first capture: label to
    the learner, update, weights to the agent, one episode (~1 ms), trajectory to the learner,
    LabelRequest to the console, drawn. An upper bound of publication-to-screen."""
    tmux = Tmux(a.socket, a.target)
    answered, last_key = set(), None
    while len(answered) < a.count:
        end = time.monotonic() + a.timeout
        row = None
        while row is None:
            for t in tmux.capture().text[1:]:
                parts = t[1:].split()
                if len(parts) >= 2 and parts[1] == a.agent and parts[0] not in answered:
                    row = parts[0]
                    break
            if row is None:
                if time.monotonic() > end:
                    print(f"appear: no new request of {a.agent} on the screen within {a.timeout} s", file=sys.stderr)
                    return 1
                time.sleep(0.002)
        seen = time.monotonic()
        if last_key is not None:
            print(round(1000 * (seen - last_key), 1), flush=True)
        # The request is the only row (the queue was empty): selected, s/f act on it from the queue.
        tmux.keys("f")
        last_key = time.monotonic()
        answered.add(row)
    return 0


def pct(xs, q):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(q * (len(xs) - 1))))] if xs else None


def cmd_report(a):
    dec = json.load(open(a.decisions))
    ev = json.load(open(a.eval))
    truth = {e["instr_id"]: e["sr"] >= 0.5 for e in ev["episodes"]}
    d = dec["decisions"]
    missing = [i for i in d if i not in truth]
    if missing:
        print(f"report: {len(missing)} decided episodes have no prediction, e.g. {missing[:3]}", file=sys.stderr)
        return 1
    n = len(d)
    cm = dict(tp=0, fp=0, fn=0, tn=0)  # positive = success
    for i, x in d.items():
        t, p = truth[i], x["success"]
        cm["tp" if t and p else "fp" if p else "fn" if t else "tn"] += 1
    sr = sum(truth[i] for i in d) / n
    # The old view showed no evidence: the rule never fires there, it says failure every time.
    old_correct = sum(1 for i in d if not truth[i])
    secs = dec["decision_s"]
    rep = dict(
        episodes=n,
        accuracy_with_evidence=(cm["tp"] + cm["tn"]) / n,
        accuracy_without_evidence=old_correct / n,
        success_rate_of_these_episodes=sr,
        confusion_with_evidence=dict(truth_success_said_success=cm["tp"], truth_failure_said_success=cm["fp"],
                                     truth_success_said_failure=cm["fn"], truth_failure_said_failure=cm["tn"]),
        confusion_without_evidence=dict(truth_success_said_success=0, truth_failure_said_success=0,
                                        truth_success_said_failure=cm["tp"] + cm["fn"],
                                        truth_failure_said_failure=cm["fp"] + cm["tn"]),
        precision_success=cm["tp"] / (cm["tp"] + cm["fp"]) if cm["tp"] + cm["fp"] else None,
        recall_success=cm["tp"] / (cm["tp"] + cm["fn"]) if cm["tp"] + cm["fn"] else None,
        episodes_with_any_highlight=sum(1 for x in d.values() if x["any_highlight"]),
        typist_wall_s=dec["wall_s"],
        typist_decisions_per_min=60 * n / dec["wall_s"] if dec["wall_s"] > 0 else None,
        typist_busy_decisions_per_min=60 * n / sum(secs) if sum(secs) > 0 else None,
        seconds_per_decision_p50=pct(secs, 0.5),
        seconds_per_decision_p99=pct(secs, 0.99),
        seconds_per_decision_mean=statistics.mean(secs) if secs else None,
    )
    if a.extra:
        rep.update(json.load(open(a.extra)))
    json.dump(rep, open(a.out, "w"), indent=1)
    print(json.dumps(rep, indent=1))
    return 0


def main():
    p = argparse.ArgumentParser()
    sub = p.add_subparsers(dest="cmd", required=True)
    t = sub.add_parser("type")
    t.add_argument("--socket", required=True)
    t.add_argument("--target", required=True)
    t.add_argument("--episodes", type=int, required=True)
    t.add_argument("--out", required=True)
    t.add_argument("--timeout", type=float, default=120)
    ap = sub.add_parser("appear")
    ap.add_argument("--socket", required=True)
    ap.add_argument("--target", required=True)
    ap.add_argument("--agent", required=True)
    ap.add_argument("--count", type=int, required=True)
    ap.add_argument("--timeout", type=float, default=30)
    r = sub.add_parser("report")
    r.add_argument("--decisions", required=True)
    r.add_argument("--eval", required=True)
    r.add_argument("--out", required=True)
    r.add_argument("--extra", default="")
    a = p.parse_args()
    return dict(type=cmd_type, appear=cmd_appear, report=cmd_report)[a.cmd](a)


if __name__ == "__main__":
    sys.exit(main())
