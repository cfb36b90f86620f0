// Writes the harnesses' seed inputs, every one made by the project's own writers: wire samples
// serialised by the generated type supports from real messages, a learner journal and an agent
// outbox written by their classes, a console journal written by a LabelDesk (and the same records
// in the journal's first format, which readers still accept), checkpoints and a
// learner state encoded by the checkpoint code, a tiny synthetic world from the world generator,
// the house memory an agent would keep of that world's episodes (its observations, its building
// state, and the HouseMemory sample it publishes), and the deployment configurations (the
// shipped files and every field at its default).
//   fuzz_make_seeds OUT_DIR SOURCE_DIR  →  OUT_DIR/<harness>/<name>
// The committed corpora are these seeds merged with what the fuzzer found (deploy/fuzz.sh).
#include <fastdds/rtps/common/SerializedPayload.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "agent/agent_outbox.h"
#include "common/adapt/replay.h"
#include "common/adapt/self_head.h"
#include "common/checkpoint/checkpoint.h"
#include "common/config/config_file.h"
#include "common/core/hash.h"
#include "common/core/record_log.h"
#include "common/data/objects.h"
#include "common/data/view_features.h"
#include "common/data/view_features_hdf5.h"
#include "common/dds/convert.h"
#include "common/dds/weights_parts.h"
#include "common/graph/nav_graph.h"
#include "common/memory/memory_codec.h"
#include "common/nav/memory_observe.h"
#include "common/nav/observation.h"
#include "common/service/records.h"
#include "common/world/dataset_writer.h"
#include "common/world/world_generator.h"
#include "learner/learner_journal.h"
#include "learner/validate.h"
#include "oracle_console/journal.h"
#include "oracle_console/label_desk.h"
#include "proto/learner_state.pb.h"
#include "tests/fuzz/fuzz_util.h"
#include "tests/oracle_console/journal_formats.h"

namespace {

namespace fs = std::filesystem;
using namespace atena;
int failures = 0;

void Check(bool ok, const std::string& what) {
  if (!ok) {
    std::fprintf(stderr, "make_seeds: %s\n", what.c_str());
    ++failures;
  }
}
void Check(const Status& st, const std::string& what) {
  Check(st.ok(), what + ": " + (st.ok() ? "" : st.message()));
}

fs::path out_root;
void Seed(const std::string& harness, const std::string& name, const std::string& bytes) {
  fs::create_directories(out_root / harness);
  fuzz::WriteBytes(out_root / harness / name, bytes);
}
std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// The policy of fuzz::FuzzPolicyConfig() and an episode it navigated (π and states recorded).
struct Model {
  model::PolicyConfig cfg = fuzz::FuzzPolicyConfig();
  std::unique_ptr<model::Policy<float>> policy;
  Tokenizer tok;
  Model() {
    std::vector<std::string> words;
    for (int i = 0; i < cfg.vocab_size; ++i) words.push_back("w" + std::to_string(i));
    tok = Tokenizer::FromWords(words, cfg.max_tokens);
    policy = std::make_unique<model::Policy<float>>(cfg);
  }
  TrajectoryMsg Episode(uint32_t run, uint64_t index, Task task) const {
    TrajectoryMsg m;
    m.agent_id = "agent-1";
    m.model_id = kSharedModelId;
    m.episode_index = index;
    m.episode_uid = EpisodeUid(run, index);
    m.dataset = task;
    m.instruction = "walk past the table and stop at the door";
    Trajectory& t = m.traj;
    t.instr_id = "7_" + std::to_string(index);
    t.scan = "scan";
    t.memory_version = index;  // 0 (no memory) for the first episode of a run
    t.tokens = {2, 4, 6, 8};
    model::Rng rng(9 + index);
    const int ks[] = {3, 4, 2};
    m.path_ids = {"vp0"};
    t.path = {0};
    for (int s = 0; s < 3; ++s) {
      StepRecord st;
      st.features.resize(ks[s], cfg.candidate_dim);
      for (int i = 0; i < st.features.size(); ++i) st.features.data()[i] = static_cast<float>(rng.Normal());
      st.action = s < 2 ? 0 : ks[s] - 1;
      std::vector<std::string> cands;
      for (int k = 0; k + 1 < ks[s]; ++k) cands.push_back("vp" + std::to_string(s + 1 + k));
      cands.push_back("");
      m.candidate_ids.push_back(cands);
      if (s < 2) {
        m.path_ids.push_back(cands[0]);
        t.path.push_back(s + 1);
      }
      t.steps.push_back(st);
    }
    t.stopped = true;
    model::Policy<float>::EpisodeCache ep;
    adapt::Replay(*policy, t, &ep);
    for (int s = 0; s < ep.num_steps; ++s) {
      t.steps[s].probs = ep.steps[s].softmax.probs;
      t.steps[s].entropy = ep.steps[s].entropy;
      t.steps[s].state = Eigen::VectorXf::Zero(cfg.dim);
    }
    return m;
  }
};

template <typename Msg>
std::string Serialized(const Msg& m) {
  typename dds::WireOf<Msg>::Type w;
  dds::ToWire(m, &w);
  auto back = dds::FromWire(w);
  Check(back.status(), std::string("FromWire refuses the seed for ") + dds::WireOf<Msg>::kTopic);
  typename dds::WireOf<Msg>::PubSub type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&w)());
  Check(type.serialize(&w, &payload), "serialize failed");
  return std::string(reinterpret_cast<const char*>(payload.data), payload.length);
}

void WireSeeds(const Model& model) {
  TrajectoryMsg t = model.Episode(3, 0, Task::kR2R);
  Check(ValidateTrajectoryFor(t.traj, model.cfg), "the seed trajectory does not fit the fuzz model");
  Seed("wire", "trajectory", std::string(1, '\0') + Serialized(t));
  TrajectoryMsg r = model.Episode(3, 1, Task::kReverie);
  r.traj.obj_ids = {4, 9};
  r.traj.pred_obj_id = 9;
  Seed("wire", "trajectory_reverie", std::string(1, '\0') + Serialized(r));

  LabelRequestMsg q;
  q.learner_id = "learner-1";
  q.slot = 2;
  q.agent_id = "agent-1";
  q.episode_uid = EpisodeUid(3, 0);
  q.learner_epoch = 1765000000000;
  q.instr_id = "7_0";
  q.scan = "scan";
  q.instruction = t.instruction;
  q.path_ids = t.path_ids;
  q.step_confidence = {0.5f, 0.25f, 0.75f};
  q.mean_entropy = 0.9f;
  q.policy_version = 4;
  Seed("wire", "label_request", std::string(1, '\1') + Serialized(q));
  q.open = false;
  q.closed_by = "console-1";
  Seed("wire", "label_request_closed", std::string(1, '\1') + Serialized(q));

  LabelMsg l{"agent-1", EpisodeUid(3, 0), true, "console-1", 1765000000123};
  Seed("wire", "label", std::string(1, '\2') + Serialized(l));

  AckMsg a;
  a.agent_id = "agent-1";
  a.episode_uid = EpisodeUid(3, 0);
  a.model_id = kSharedModelId;
  a.weights_version = 5;
  a.updated = true;
  a.route = AckRoute::kHuman;
  a.learner_id = "learner-1";
  a.learner_epoch = 1765000000000;
  Seed("wire", "ack", std::string(1, '\3') + Serialized(a));

  LabelAckMsg la{"console-1", "agent-1",    EpisodeUid(3, 0), LabelOutcome::kDuplicate,
                 "learner-1", 1765000000000};
  Seed("wire", "label_ack", std::string(1, '\4') + Serialized(la));

  StatusMsg s;
  s.id = "learner-1";
  s.instance = 77;
  s.role = kRoleLearner;
  s.health = "ok";
  s.detail = "3 episodes";
  s.model_id = kSharedModelId;
  s.model_version = 5;
  s.counters = {{"episodes", 3}, {"rejected", 0}};
  s.unix_ms = 1765000000456;
  Seed("wire", "status", std::string(1, '\5') + Serialized(s));
}

void WeightsSeeds(const Model& model) {
  WeightsMsg m;
  m.model_id = kSharedModelId;
  m.learner_id = "learner-1";
  m.epoch = 1765000000000;
  m.weights.version = 4;
  const auto& params = model.policy->params();
  for (int i = 0; i < params.size() && i < 6; ++i) {
    m.weights.names.push_back(params.at(i).name);
    m.weights.values.push_back(params.at(i).value);
  }
  m.checksum = WeightsChecksum(m.weights);
  dds::WireOf<WeightsMsg>::PubSub type;
  auto parts_of = [&](const dds::WeightsPlan& plan) {
    std::vector<std::string> parts;
    for (uint32_t p = 0; p < plan.size(); ++p) {
      wire::Weights w;
      dds::WeightsPartToWire(m, plan, p, &w);
      eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&w)());
      Check(type.serialize(&w, &payload), "serialize weights failed");
      parts.emplace_back(reinterpret_cast<const char*>(payload.data), payload.length);
    }
    return parts;
  };
  Seed("weights", "set_of_8", fuzz::JoinParts(parts_of(dds::PlanWeightsParts(m.weights))));
  Seed("weights", "set_of_3", fuzz::JoinParts(parts_of(dds::PlanWeightsParts(m.weights, 64))));
  m.weights.names.resize(1);
  m.weights.values.resize(1);
  m.checksum = WeightsChecksum(m.weights);
  Seed("weights", "one_tensor", fuzz::JoinParts(parts_of(dds::PlanWeightsParts(m.weights, 1 << 20))));
}

// Framed-mode parts of a record log: type byte + payload per record.
std::vector<std::string> LogParts(const std::string& path) {
  std::vector<LogRecord> records;
  auto log = RecordLog::Open(path, &records);
  Check(log.status(), "reading back " + path);
  std::vector<std::string> parts;
  for (const auto& r : records) parts.push_back(std::string(1, static_cast<char>(r.type)) + r.payload);
  return parts;
}

void RecordsSeeds(const Model& model, const fs::path& scratch) {
  constexpr uint64_t kFingerprint = 0x5eed;  // records_fuzz.cc's
  const std::string dir = (scratch / "learner").string();
  {
    auto j = LearnerJournal::Open(dir, kFingerprint, nullptr);
    Check(j.status(), "learner journal");
    if (!j.ok()) return;
    (void)(*j)->Append(WalKind::kStart, EncodeStart(kFingerprint, 1765000000000));
    (void)(*j)->Append(WalKind::kTrajectory, EncodeTrajectory(model.Episode(3, 0, Task::kR2R)));
    (void)(*j)->Append(WalKind::kLabel,
                       EncodeLabel(LabelMsg{"agent-1", EpisodeUid(3, 0), true, "console-1", 1}));
    (void)(*j)->Append(WalKind::kTimeout,
                       EncodeLabel(LabelMsg{"agent-1", EpisodeUid(3, 1), false, "timeout", 2}));
    (void)(*j)->Append(WalKind::kDuplicate, "t");
    Check((*j)->Sync(), "learner journal sync");
  }
  const std::string wal = Slurp(dir + "/wal.log");
  Seed("records", "learner_raw", fuzz::JoinParts({std::string(1, '\0'), wal}));
  std::vector<std::string> framed = {std::string(1, '\2')};
  for (auto& p : LogParts(dir + "/wal.log")) framed.push_back(p);
  Seed("records", "learner_framed", fuzz::JoinParts(framed));
  {
    auto j = LearnerJournal::Open(dir, kFingerprint, nullptr);
    proto::LearnerSnapshot s;
    s.set_learner_id("learner-1");
    s.set_epoch(1765000000000);
    Check((*j)->WriteSnapshot(&s), "learner snapshot");
    (void)(*j)->Append(WalKind::kDuplicate, "l");
    Check((*j)->Sync(), "learner journal sync");
  }
  Seed("records", "learner_snapshot",
       fuzz::JoinParts({std::string(1, '\4'), Slurp(dir + "/wal.log"), Slurp(dir + "/snapshot.pb")}));

  const std::string adir = (scratch / "agent").string();
  {
    auto o = AgentOutbox::Open(adir, "fuzz-agent", 0xfeed, 100, OutboxStart::kFresh);
    Check(o.status(), "agent outbox");
    if (!o.ok()) return;
    for (uint64_t i = 0; i < 3; ++i) {
      TrajectoryMsg t = model.Episode((*o)->run_id(), i, Task::kR2R);
      t.agent_id = "fuzz-agent";
      Prediction p{t.traj.instr_id, t.path_ids, -1};
      Check((*o)->Add(std::move(t), p), "outbox add");
    }
    Check((*o)->Flush(), "outbox flush");
    Check((*o)->MarkAcked(EpisodeUid((*o)->run_id(), 0)), "outbox ack");
    Check((*o)->Flush(), "outbox flush");
  }
  const std::string preds = Slurp(adir + "/predictions.jsonl");
  Seed("records", "agent_raw", fuzz::JoinParts({std::string(1, '\5'), Slurp(adir + "/outbox.log"), preds}));
  std::vector<std::string> aframed = {std::string(1, '\7')};
  for (auto& p : LogParts(adir + "/outbox.log")) aframed.push_back(p);
  aframed.push_back(preds);
  Seed("records", "agent_framed", fuzz::JoinParts(aframed));
  Seed("records", "agent_run_json",
       fuzz::JoinParts(
           {std::string(1, '\x0d'), Slurp(adir + "/outbox.log"), Slurp(adir + "/run.json"), preds}));
}

void ConsoleJournalSeeds(const fs::path& scratch) {
  const std::string path = (scratch / "console.journal").string();
  console::DeskOptions o;
  o.labeler_id = "console-1";
  o.grace_s = 0;
  o.journal_path = path;
  const auto now = console::Clock::now();
  {
    auto desk = console::LabelDesk::Open(o, now);
    Check(desk.status(), "label desk");
    if (!desk.ok()) return;
    for (uint64_t i = 0; i < 4; ++i) {
      LabelRequestMsg q;
      q.learner_id = "learner-1";
      q.slot = static_cast<uint32_t>(i);
      q.agent_id = "agent-1";
      q.episode_uid = EpisodeUid(3, i);
      q.learner_epoch = 1765000000000;
      q.instr_id = "7_" + std::to_string(i);
      q.path_ids = {"vp0", "vp1"};
      q.step_confidence = {0.5f};
      (*desk)->OnRequest(q, now);
    }
    Check((*desk)->Decide({"agent-1", EpisodeUid(3, 0)}, true, now), "decide 0");
    Check((*desk)->Decide({"agent-1", EpisodeUid(3, 1)}, false, now), "decide 1");
    Check((*desk)->Decide({"agent-1", EpisodeUid(3, 2)}, true, now), "decide 2");
    Check((*desk)->Undo(now).status(), "undo 2");
    Check((*desk)->Decide({"agent-1", EpisodeUid(3, 3)}, true, now), "decide 3");
    for (const LabelMsg& l : (*desk)->Due(now))
      Check((*desk)->MarkSent({l.agent_id, l.episode_uid}, now), "sent");
    (*desk)->OnAck(LabelAckMsg{"console-1", "agent-1", EpisodeUid(3, 0), LabelOutcome::kApplied, "learner-1",
                               1765000000000},
                   now);
    LabelRequestMsg closed;
    closed.learner_id = "learner-1";
    closed.slot = 1;
    closed.agent_id = "agent-1";
    closed.episode_uid = EpisodeUid(3, 1);
    closed.open = false;
    closed.closed_by = "console-2";
    (*desk)->OnRequest(closed, now);
  }
  const std::string file = Slurp(path);
  Seed("console_journal", "raw", std::string(1, '\0') + file);
  // The framed forms: each record's body (record-log payloads), framed by the harness in either
  // format; and the same records as a console before the record-log format wrote them.
  auto read = console::ReadJournal(path);
  Check(read.status(), "console journal read back");
  if (!read.ok()) return;
  Check(!read->legacy && read->damage.empty(), "the console journal is in the record-log format, whole");
  std::vector<std::string> bodies;
  for (const console::JournalEntry& e : read->entries) bodies.push_back(testing::RecordBody(e));
  Check(!bodies.empty(), "the console journal has no records");
  Seed("console_journal", "framed", std::string(1, '\3') + fuzz::JoinParts(bodies));
  Seed("console_journal", "framed_legacy", std::string(1, '\1') + fuzz::JoinParts(bodies));
  Seed("console_journal", "raw_legacy", std::string(1, '\0') + testing::LegacyJournalBytes(read->entries));
}

void CheckpointSeeds(const Model& model) {
  CheckpointMeta meta;
  meta.visual_dim = 8;
  meta.notes = "fuzz seed";
  auto plain = EncodeCheckpoint(*model.policy, model.tok, meta);
  Check(plain.status(), "encode checkpoint");
  if (!plain.ok()) return;
  Seed("checkpoint", "policy", std::string(1, '\0') + *plain);
  adapt::SelfHead<float> head(model.cfg.dim, 3);
  auto with_head = EncodeCheckpoint(*model.policy, model.tok, meta, &head.params());
  Check(with_head.status(), "encode checkpoint with head");
  if (with_head.ok()) Seed("checkpoint", "policy_with_head", std::string(1, '\0') + *with_head);

  proto::LearnerState s;
  s.set_format_version(1);
  s.set_learner_id("learner-1");
  s.set_method("atena");
  s.set_model_id(kSharedModelId);
  s.set_weights_version(4);
  s.set_episodes_routed(9);
  s.set_policy(*plain);
  auto* t = s.add_method_state();
  t->set_name("self_head.fc1.w");
  t->set_rows(2);
  t->set_cols(2);
  for (float v : {0.5f, -0.25f, 1.0f, 0.0f}) t->add_data(v);
  s.set_checksum(0);
  const std::string body = s.SerializeAsString();
  s.set_checksum(Checksum64(body.data(), body.size()));
  Seed("checkpoint", "learner_state", std::string(1, '\2') + s.SerializeAsString());
}

// Keeps the first `n` viewpoints of a connectivity file (and their columns).
nlohmann::json TrimConnectivity(const nlohmann::json& j, size_t n) {
  nlohmann::json out = nlohmann::json::array();
  for (size_t i = 0; i < j.size() && i < n; ++i) {
    nlohmann::json e = j[i];
    for (const char* k : {"visible", "unobstructed"}) {
      nlohmann::json a = nlohmann::json::array();
      for (size_t c = 0; c < n && c < e[k].size(); ++c) a.push_back(e[k][c]);
      e[k] = a;
    }
    out.push_back(e);
  }
  return out;
}

// Feature files as the project writes them: R2R TSV and HDF5, two viewpoints of 36 × 4.
void FeaturesSeeds(const fs::path& scratch) {
  std::vector<ViewFeatureRecord> recs;
  for (int i = 0; i < 2; ++i) {
    ViewFeatureRecord r{"scan", "vp" + std::to_string(i), std::vector<float>(ViewFeatures::kViews * 4)};
    for (size_t k = 0; k < r.values.size(); ++k)
      r.values[k] = 0.5f * static_cast<float>(k) - static_cast<float>(i);
    recs.push_back(std::move(r));
  }
  const fs::path tsv = scratch / "f.tsv", h5 = scratch / "f.h5";
  Check(WriteViewFeaturesTsv(tsv.string(), recs, 4), "features tsv");
  Check(WriteViewFeaturesHdf5(h5.string(), recs, 4), "features h5");
  Seed("features", "tsv", std::string(1, '\0') + Slurp(tsv));
  Seed("features", "h5", std::string(1, '\1') + Slurp(h5));
}

void JsonSeeds(const fs::path& scratch) {
  world::WorldOptions o;
  o.train_houses = 1;
  o.unseen_houses = 1;
  o.r2r = {1, 1, 1};
  o.reverie = {1, 1, 1};
  o.write_meta = false;
  auto w = world::GenerateWorld(o, 1);
  Check(w.status(), "world");
  if (!w.ok()) return;
  const fs::path dir = scratch / "world";
  Check(world::WriteWorld(*w, dir.string(), true), "write world");
  // One scan: the first episode's.
  auto r2r = nlohmann::json::parse(Slurp(dir / "R2R_val_unseen.json"));
  auto rev = nlohmann::json::parse(Slurp(dir / "REVERIE_val_unseen.json"));
  const std::string scan = r2r[0]["scan"];
  auto conn = nlohmann::json::parse(Slurp(dir / "connectivity" / (scan + "_connectivity.json")));
  const std::string small = TrimConnectivity(conn, 8).dump();
  Seed("json_loaders", "connectivity", std::string(1, '\0') + small);
  Seed("json_loaders", "r2r", std::string(1, '\1') + nlohmann::json::array({r2r[0]}).dump());
  Seed("json_loaders", "reverie", std::string(1, '\2') + nlohmann::json::array({rev[0]}).dump());
  std::string bbox_file;
  nlohmann::json bboxes = nlohmann::json::object();
  for (const auto& e : fs::directory_iterator(dir / "BBox")) {
    const std::string name = e.path().stem().string();
    auto j = nlohmann::json::parse(Slurp(e.path()));
    if (j.begin() == j.end() || j.begin()->empty()) continue;
    if (bbox_file.empty()) {
      // Renamed as the harness writes it (BBox/scan_vp.json): the record's key becomes "vp".
      nlohmann::json r = nlohmann::json::object();
      r["vp"] = *j.begin();
      bbox_file = r.dump();
    }
    if (bboxes.size() < 2) bboxes[name] = j;
  }
  Check(!bbox_file.empty(), "no BBox file with objects");
  Seed("json_loaders", "bbox_file", std::string(1, '\3') + bbox_file);
  Seed("json_loaders", "bboxes_json", std::string(1, '\4') + bboxes.dump());
  nlohmann::json preds = nlohmann::json::array();
  for (size_t j = 0; j < r2r[0]["instructions"].size(); ++j) {
    nlohmann::json traj = nlohmann::json::array();
    for (const auto& vp : r2r[0]["path"]) traj.push_back({vp, 0.0, 0.0});
    preds.push_back({{"instr_id", std::to_string(r2r[0]["path_id"].get<long>()) + "_" + std::to_string(j)},
                     {"trajectory", traj}});
  }
  Seed("json_loaders", "predictions", std::string(1, '\5') + preds.dump());
  const std::string full = conn.dump();
  Seed("json_loaders", "evaluate_r2r",
       std::string(1, '\6') +
           fuzz::JoinParts({scan, full, nlohmann::json::array({r2r[0]}).dump(), preds.dump()}));
}

// The house memory of the world JsonSeeds wrote (scratch/world): what an agent observes on the
// REVERIE and R2R episodes of one scan (common/nav/memory_observe.h, the BBox objects included),
// the building it feeds them to, and the HouseMemory sample that publishes it.
void MemorySeeds(const fs::path& scratch) {
  const fs::path dir = scratch / "world";
  auto rev = nlohmann::json::parse(Slurp(dir / "REVERIE_val_unseen.json"));
  auto r2r = nlohmann::json::parse(Slurp(dir / "R2R_val_unseen.json"));
  const std::string scan = rev[0]["scan"];
  auto g = LoadConnectivityFile((dir / "connectivity" / (scan + "_connectivity.json")).string(), scan);
  Check(g.status(), "memory seeds: connectivity of " + scan);
  auto objects = ObjectIndex::Load((dir / "BBox").string(), {scan});
  Check(objects.status(), "memory seeds: BBox of " + scan);
  if (!g.ok() || !objects.ok()) return;
  ObservationEncoder enc(&*objects);
  std::vector<memory::EpisodeObservations> eps;
  uint64_t index = 0;
  for (const auto* file : {&rev, &r2r})
    for (const auto& e : *file) {
      if (e["scan"] != scan) continue;
      Trajectory t;
      t.scan = scan;
      t.instr_id = "memory_" + std::to_string(index);
      for (const auto& vp : e["path"]) t.path.push_back(g->index_of(vp.get<std::string>()));
      if (std::find(t.path.begin(), t.path.end(), -1) != t.path.end()) {
        Check(false, "memory seeds: a path viewpoint not in the graph of " + scan);
        continue;
      }
      auto ep = ObserveEpisode(enc, *g, t, EpisodeUid(3, index++));
      Check(ep.status(), "memory seeds: observing " + t.instr_id);
      if (ep.ok()) eps.push_back(std::move(ep).value());
    }
  Check(!eps.empty(), "memory seeds: no episode in " + scan);
  if (eps.empty()) return;
  const memory::MemoryBounds bounds;
  memory::BuildingMemory m(scan);
  for (const auto& ep : eps) m.Feed(ep, bounds);
  Check(m.ValidateStructure(bounds), "memory seeds: the building");
  Seed("memory", "building", std::string(1, '\0') + memory::EncodeBuildingMemory(m));
  Seed("memory", "building_empty",
       std::string(1, '\0') + memory::EncodeBuildingMemory(memory::BuildingMemory(scan)));
  Seed("memory", "episode", std::string(1, '\1') + memory::EncodeEpisodeObservations(eps[0]));
  // With image summaries, as an encoder reading a feature file of width 4 observes them.
  memory::EpisodeObservations with_images = eps[0];
  for (size_t i = 0; i < with_images.steps.size(); ++i)
    with_images.steps[i].image_summary = {0.25f * static_cast<float>(i), -1.5f, 3.0f, 0.0f};
  Seed("memory", "episode_images", std::string(1, '\1') + memory::EncodeEpisodeObservations(with_images));
  memory::BuildingMemory mi = m;
  mi.Feed(with_images, bounds);
  Seed("memory", "building_images", std::string(1, '\0') + memory::EncodeBuildingMemory(mi));
  HouseMemoryMsg h;
  h.scan = scan;
  h.writer_id = "agent-1";
  h.version = m.version();
  h.state = memory::EncodeBuildingMemory(m);
  Seed("memory", "house_memory", std::string(1, '\2') + Serialized(h));
}

void ConfigSeeds(const fs::path& source) {
  for (const char* f : {"r2r.textproto", "reverie.textproto"})
    Seed("config", f, Slurp(source / "deploy" / "config" / f));
  proto::Deployment d;
  config::FillDefaults(&d);
  Seed("config", "every_default.textproto", config::ConfigText(d));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s OUT_DIR SOURCE_DIR\n", argv[0]);
    return 2;
  }
  out_root = argv[1];
  const fs::path scratch = out_root / ".scratch";
  fs::remove_all(scratch);
  fs::create_directories(scratch);
  Model model;
  WireSeeds(model);
  WeightsSeeds(model);
  RecordsSeeds(model, scratch);
  ConsoleJournalSeeds(scratch);
  CheckpointSeeds(model);
  JsonSeeds(scratch);
  MemorySeeds(scratch);  // reads the world JsonSeeds wrote
  FeaturesSeeds(scratch);
  ConfigSeeds(argv[2]);
  fs::remove_all(scratch);
  if (failures > 0) return 1;
  std::printf("make_seeds: seeds written to %s\n", argv[1]);
  return 0;
}
