#include "oracle_console/console_app.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>

#include "common/service/wakeup.h"
#include "oracle_console/keymap.h"
#include "oracle_console/label_link.h"

namespace atena::console {

namespace {
constexpr int kScrollPage = 10;  // lines (detail) or rows (queue) per PgUp/PgDn

Clock::duration Seconds(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}
}  // namespace

ConsoleApp::ConsoleApp(const ConsoleAppOptions& options, LabelDesk* desk, const OraclePorts& ports,
                       Reader<StatusMsg>* learner_status, Display* display)
    : options_(options),
      desk_(desk),
      ports_(ports),
      learner_status_(learner_status),
      display_(display),
      heartbeat_(desk->options().labeler_id, kRoleConsole, options.status_period_s, ports.status),
      stats_(options.clock ? options.clock() : Clock::now()) {
  sys_.domain = options_.domain;
  if (!desk_->warnings().empty()) view_.message = "journal: " + desk_->warnings().front();
  ports_.requests->SetNotify([this] { wake_.Poke(); });
  if (ports_.label_acks != nullptr) ports_.label_acks->SetNotify([this] { wake_.Poke(); });
  if (learner_status_ != nullptr) learner_status_->SetNotify([this] { wake_.Poke(); });
}

ConsoleApp::~ConsoleApp() {
  ports_.requests->SetNotify({});
  if (ports_.label_acks != nullptr) ports_.label_acks->SetNotify({});
  if (learner_status_ != nullptr) learner_status_->SetNotify({});
}

void ConsoleApp::TakeSamples(Clock::time_point now) {
  while (auto r = ports_.requests->TryTake()) {
    if (!r->ok() || r->value().disposed) continue;
    const LabelRequestMsg& m = r->value().value;
    const Key key{m.agent_id, m.episode_uid};
    const bool shown = desk_->Find(key) != nullptr;
    desk_->OnRequest(m, now);
    if (!shown && desk_->Find(key) != nullptr) arrivals_.Arrived(m.requested_unix_ms);
  }
  if (learner_status_ != nullptr) {
    while (auto s = learner_status_->TryTake()) {
      if (!s->ok() || s->value().disposed || s->value().value.role != kRoleLearner) continue;
      const StatusMsg& m = s->value().value;
      learner_seen_[m.id] = now;
      sys_.model_version = m.model_version;
      sys_.human_share = m.counter("human_share", -1);
      sys_.human_budget = m.counter("human_budget", -1);
      sys_.rollbacks = static_cast<long>(m.counter("rollbacks", 0));
      const std::string me = "labeler/" + desk_->options().labeler_id + "/";
      sys_.gold_checked = static_cast<long>(m.counter(me + "gold_checked", -1));
      sys_.gold_accuracy = m.counter(me + "gold_accuracy", 0);
      sys_.filtered = m.counter(me + "filtered", 0) > 0;
    }
  }
  sys_.learners.clear();
  for (const auto& [id, t] : learner_seen_)
    if (now - t < Seconds(options_.learner_fresh_s)) sys_.learners.push_back(id);
}

void ConsoleApp::SendDue(Clock::time_point now) {
  const LinkReport r = ExchangeLabels(desk_, ports_, now);
  // Whatever was not written stays sent (and journaled): it is written again.
  if (!r.error.empty()) view_.message = "not sent yet: " + r.error;
}

void ConsoleApp::Beat(Clock::time_point now) {
  if (!heartbeat_.Due(now)) return;
  StatusCounters rejected;
  ports_.requests->AppendRejected(&rejected);
  if (ports_.label_acks != nullptr) ports_.label_acks->AppendRejected(&rejected);
  if (learner_status_ != nullptr) learner_status_->AppendRejected(&rejected);
  StatusCounters c{
      {"queue", static_cast<double>(desk_->Queue().size())},
      {"pending", static_cast<double>(desk_->pending())},
      {"unconfirmed", static_cast<double>(desk_->unconfirmed())},
      {"labeled", static_cast<double>(desk_->labeled())},
      {"decisions", static_cast<double>(stats_.decisions())},
      {"undo_rate", stats_.undo_rate()},
      {"decisions_per_minute", stats_.decisions_per_minute(now)},
      {"median_decision_s", std::isfinite(stats_.median_decision_s()) ? stats_.median_decision_s() : -1.0},
      {"request_to_screen_p50_ms", std::isfinite(arrivals_.p50_ms()) ? arrivals_.p50_ms() : -1.0},
      {"request_to_screen_p99_ms", std::isfinite(arrivals_.p99_ms()) ? arrivals_.p99_ms() : -1.0}};
  c.insert(c.end(), rejected.begin(), rejected.end());
  heartbeat_.Beat(now, "ok", "", {}, std::move(c));
}

// The queue changes under the cursor (requests closed elsewhere, decisions taken): keep the
// selection on a row and leave the detail view when nothing is left to show.
void ConsoleApp::FitView() {
  const size_t n = desk_->Queue().size();
  if (view_.selected >= n) view_.selected = n == 0 ? 0 : n - 1;
  if (view_.mode == Mode::kDetail && n == 0) view_.mode = Mode::kQueue;
}

const Evidence* ConsoleApp::SelectedEvidence() {
  if (view_.mode != Mode::kDetail) return nullptr;
  const auto queue = desk_->Queue();
  if (view_.selected >= queue.size()) return nullptr;
  const LabelRequestMsg& r = queue[view_.selected]->request;
  const Key key{r.agent_id, r.episode_uid};
  if (evidence_key_ != key) {
    evidence_ = BuildEvidence(r, options_.graphs, options_.objects);
    evidence_key_ = key;
  }
  return &evidence_;
}

bool ConsoleApp::OnKey(int key) {
  if (view_.mode == Mode::kConfirmQuit) {
    view_.mode = Mode::kQueue;
    return key == 'y' || key == 'Y';
  }
  const Binding* b = Lookup(key);
  if (b == nullptr) return false;  // KEY_RESIZE and unbound keys: just redraw
  if (b->action == Action::kDown || b->action == Action::kUp) view_.scroll = 0;
  const auto queue = desk_->Queue();
  const QueuedRequest* sel = view_.selected < queue.size() ? queue[view_.selected] : nullptr;
  const Key sel_key = sel ? Key{sel->request.agent_id, sel->request.episode_uid} : Key{};
  // Copied before the desk acts: Decide and Skip move the request, invalidating `sel`.
  const std::string sel_instr = sel ? sel->request.instr_id : "";
  view_.message.clear();
  switch (b->action) {
    case Action::kSuccess:
    case Action::kFailure: {
      if (sel == nullptr || view_.mode == Mode::kHelp) break;
      const bool success = b->action == Action::kSuccess;
      const Status d = desk_->Decide(sel_key, success, Now());
      if (d.ok()) stats_.Decided(sel_key, Now());
      view_.message =
          d.ok() ? sel_instr + (success ? ": success" : ": failure") + " (pending, u undoes)" : d.message();
      view_.mode = Mode::kQueue;
      break;
    }
    case Action::kSkip:
      if (sel != nullptr) {
        const Status d = desk_->Skip(sel_key);
        view_.message = d.ok() ? sel_instr + ": skipped" : d.message();
      }
      break;
    case Action::kUndo: {
      auto u = desk_->Undo(Now());
      if (u.ok()) stats_.Undone();
      view_.message = u.ok() ? "undone: back in the queue" : u.message();
      break;
    }
    case Action::kDown:
      if (view_.selected + 1 < queue.size()) ++view_.selected;
      break;
    case Action::kUp:
      if (view_.selected > 0) --view_.selected;
      break;
    case Action::kPageDown:
    case Action::kPageUp: {
      const int dir = b->action == Action::kPageDown ? 1 : -1;
      if (view_.mode == Mode::kDetail) {
        // Clamped to the evidence here; the screen clamps again to what fits its panel.
        const Evidence* ev = SelectedEvidence();
        const int lines = ev ? static_cast<int>(EvidenceLines(*ev, 80).size()) : 0;
        view_.scroll = std::clamp(view_.scroll + dir * kScrollPage, 0, std::max(0, lines - 1));
      } else if (!queue.empty()) {
        const long s = static_cast<long>(view_.selected) + dir * kScrollPage;
        view_.selected = static_cast<size_t>(std::clamp<long>(s, 0, static_cast<long>(queue.size()) - 1));
      }
      break;
    }
    case Action::kOpen:
      if (sel != nullptr) {
        view_.mode = Mode::kDetail;
        view_.scroll = 0;
      }
      break;
    case Action::kBack:
      view_.mode = Mode::kQueue;
      break;
    case Action::kHelp:
      view_.mode = view_.mode == Mode::kHelp ? Mode::kQueue : Mode::kHelp;
      break;
    case Action::kQuit:
      if (desk_->pending() + desk_->unconfirmed() == 0) return true;
      view_.mode = Mode::kConfirmQuit;
      break;
  }
  return false;
}

ConsoleExit ConsoleApp::Run(const std::atomic<bool>* also_stop) {
  auto stopped = [&] { return stop_.load() || (also_stop != nullptr && also_stop->load()); };
  ConsoleExit exit = ConsoleExit::kStopped;
  while (!stopped()) {
    const auto now = Now();
    TakeSamples(now);
    SendDue(now);
    Beat(now);
    FitView();
    {
      // The episode in front of the labeler, for the time a decision takes.
      const auto q = desk_->Queue();
      const bool looking =
          (view_.mode == Mode::kQueue || view_.mode == Mode::kDetail) && view_.selected < q.size();
      stats_.Focus(looking ? std::optional<Key>(Key{q[view_.selected]->request.agent_id,
                                                    q[view_.selected]->request.episode_uid})
                           : std::nullopt,
                   now);
      const double med = stats_.median_decision_s();
      sys_.median_decision_s = std::isfinite(med) ? med : -1;
      sys_.undo_rate = stats_.undo_rate();
    }
    display_->Draw(*desk_, view_, sys_, options_.graphs, SelectedEvidence());
    arrivals_.Drawn(
        std::chrono::duration<double, std::milli>(std::chrono::system_clock::now().time_since_epoch())
            .count());
    const int key = display_->ReadKey(options_.key_timeout_ms, wake_.fd());
    wake_.Drain();
    if (key >= 0 && OnKey(key)) {
      exit = ConsoleExit::kQuit;
      break;
    }
  }
  spdlog::info("{}: {} labels confirmed this session; at exit {} pending, {} sent but unconfirmed",
               desk_->options().labeler_id, desk_->labeled(), desk_->pending(), desk_->unconfirmed());
  if (!options_.summary_path.empty()) {
    const Status st =
        stats_.WriteSummary(options_.summary_path, desk_->options().labeler_id, desk_->labeled(),
                            sys_.gold_checked, sys_.gold_accuracy, Now(), &arrivals_);
    if (st.ok())
      spdlog::info("{}: labeler summary in {}", desk_->options().labeler_id, options_.summary_path);
    else
      spdlog::error("{}: labeler summary: {}", desk_->options().labeler_id, st.message());
  }
  return exit;
}

}  // namespace atena::console
