// What a message costs on the wire, before any transport: the CDR size of a Trajectory and of a
// Weights message (D = 128 policy, group "all"), and the CPU time to convert + serialize on the
// sending side and deserialize + validate + convert on the receiving side, plus the checksum.
// Untrained weights on a generated world: sizes and costs do not depend on the values.
// Argument 0: object-bag candidates (visual_dim 128); 1: image features of D = 768 (ViT-B/16's
// width, the world's synthetic features written at that D), the largest input real users have
// short of R2R's 2048.
#include <benchmark/benchmark.h>
#include <fastdds/rtps/common/SerializedPayload.h>

#include <algorithm>
#include <filesystem>

#include "common/adapt/adapter.h"
#include "common/dds/convert.h"
#include "common/dds/weights_parts.h"
#include "common/nav/dataset.h"
#include "common/nav/roles.h"
#include "common/world/dataset_writer.h"
#include "common/world/world_generator.h"

namespace atena {
namespace {

struct Env {
  std::string dir;
  Dataset ds;
  std::unique_ptr<ObservationEncoder> enc;
  Tokenizer tok;
  std::unique_ptr<model::Policy<float>> policy;
  std::vector<TrajectoryMsg> msgs;
  WeightsMsg weights;
  explicit Env(bool image) {
    dir = (std::filesystem::temp_directory_path() / (image ? "atena_wire_bench_image" : "atena_wire_bench"))
              .string();
    world::WorldOptions o;
    o.train_houses = 4;
    o.unseen_houses = 2;
    o.write_meta = false;
    o.feature_dim = image ? 768 : 0;
    auto w = world::GenerateWorld(o);
    if (!w.ok() || !world::WriteWorld(*w, dir, true).ok()) std::abort();
    DatasetSpec spec = WorldSpec(dir, Task::kR2R, {"val_unseen"});
    if (image) spec.features = dir + "/features/views.h5";
    auto d = LoadDataset(spec);
    if (!d.ok()) std::abort();
    ds = std::move(d).value();
    enc = image ? std::make_unique<ObservationEncoder>(nullptr, 128, CandidateInput::kImage,
                                                       ds.features_or_null())
                : std::make_unique<ObservationEncoder>(ds.objects_or_null(), 128);
    std::vector<std::string> texts;
    for (const auto& e : ds.split("val_unseen")->episodes) texts.push_back(e.instruction);
    tok = Tokenizer::Build(texts, 1);
    model::PolicyConfig c;
    c.vocab_size = tok.vocab_size();
    c.candidate_dim = enc->feature_dim();
    policy = std::make_unique<model::Policy<float>>(c);
    AgentCore agent(*policy, NavContext{enc.get(), &tok}, &ds.graphs);
    for (const auto& ep : ds.split("val_unseen")->episodes) {
      auto t = agent.Navigate(ep);
      if (!t.ok()) std::abort();
      TrajectoryMsg m;
      m.agent_id = "agent-1";
      m.model_id = kSharedModelId;
      m.dataset = Task::kR2R;
      m.instruction = ep.instruction;
      const NavGraph* g = ds.graphs.find(ep.scan);
      for (int v : t->path) m.path_ids.push_back(g->id(v));
      for (const auto& s : t->steps) {
        m.candidate_ids.emplace_back();
        for (int v : s.cand_vp) m.candidate_ids.back().push_back(v < 0 ? "" : g->id(v));
      }
      m.traj = std::move(t).value();
      msgs.push_back(std::move(m));
    }
    adapt::AdaptConfig ac;  // ATENA adapts group "all": the largest Weights message
    auto learner = LearnerCore::Create(*policy, ac, adapt::SamplingConfig());
    if (!learner.ok()) std::abort();
    (*learner)->ExportWeights(&weights.weights);
    weights.model_id = kSharedModelId;
    weights.checksum = WeightsChecksum(weights.weights);
  }
  ~Env() { std::filesystem::remove_all(dir); }
};

Env& TheEnv(bool image = false) {
  static Env* env[2] = {nullptr, nullptr};  // shared by every case; never destroyed mid-run
  if (env[image] == nullptr) env[image] = new Env(image);
  return *env[image];
}

void BM_TrajectorySend(benchmark::State& state) {
  Env& env = TheEnv(state.range(0) == 1);
  wire::Trajectory w;
  wire::TrajectoryPubSubType type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(8 << 20);
  size_t i = 0;
  double bytes = 0, most = 0;
  for (auto _ : state) {
    dds::ToWire(env.msgs[i++ % env.msgs.size()], &w);
    type.serialize(&w, &payload);
    bytes += payload.length;
    most = std::max(most, static_cast<double>(payload.length));
  }
  state.counters["bytes/msg"] = bytes / static_cast<double>(state.iterations());
  state.counters["max bytes/msg"] = most;
  state.counters["candidate_dim"] = env.enc->feature_dim();
}

void BM_TrajectoryReceive(benchmark::State& state) {
  Env& env = TheEnv(state.range(0) == 1);
  std::vector<eprosima::fastrtps::rtps::SerializedPayload_t> payloads(16);
  wire::TrajectoryPubSubType type;
  wire::Trajectory w;
  for (size_t k = 0; k < payloads.size(); ++k) {
    payloads[k].reserve(8 << 20);
    dds::ToWire(env.msgs[k % env.msgs.size()], &w);
    type.serialize(&w, &payloads[k]);
  }
  size_t i = 0;
  for (auto _ : state) {
    type.deserialize(&payloads[i++ % payloads.size()], &w);
    auto m = dds::FromWire(w);
    if (!m.ok()) state.SkipWithError(m.message().c_str());
    benchmark::DoNotOptimize(m);
  }
}

// The learner's side of one Weights set: plan the parts, convert and serialize each.
void BM_WeightsSend(benchmark::State& state) {
  Env& env = TheEnv();
  wire::Weights w;
  wire::WeightsPubSubType type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(8 << 20);
  int64_t bytes = 0;
  size_t parts = 0;
  for (auto _ : state) {
    env.weights.checksum = WeightsChecksum(env.weights.weights);
    const dds::WeightsPlan plan = dds::PlanWeightsParts(env.weights.weights);
    parts = plan.size();
    for (uint32_t p = 0; p < plan.size(); ++p) {
      dds::WeightsPartToWire(env.weights, plan, p, &w);
      type.serialize(&w, &payload);
      bytes += payload.length;
    }
  }
  state.counters["parts/msg"] = static_cast<double>(parts);
  state.SetBytesProcessed(bytes);
}

// An agent's side: deserialize every part and assemble the set (checksum included).
void BM_WeightsReceive(benchmark::State& state) {
  Env& env = TheEnv();
  wire::Weights w;
  wire::WeightsPubSubType type;
  const dds::WeightsPlan plan = dds::PlanWeightsParts(env.weights.weights);
  std::vector<eprosima::fastrtps::rtps::SerializedPayload_t> payloads(plan.size());
  int64_t set_bytes = 0;
  for (uint32_t p = 0; p < plan.size(); ++p) {
    payloads[p].reserve(2 << 20);
    dds::WeightsPartToWire(env.weights, plan, p, &w);
    type.serialize(&w, &payloads[p]);
    set_bytes += payloads[p].length;
  }
  dds::WeightsAssembler assembler;
  for (auto _ : state) {
    std::optional<Result<WeightsMsg>> whole;
    for (auto& payload : payloads) {
      type.deserialize(&payload, &w);
      whole = assembler.Add(w);
    }
    if (!whole || !whole->ok()) state.SkipWithError("the set did not assemble");
    benchmark::DoNotOptimize(whole);
  }
  state.counters["bytes/msg"] = static_cast<double>(set_bytes);
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) * set_bytes);
}

void BM_WeightsChecksum(benchmark::State& state) {
  Env& env = TheEnv();
  for (auto _ : state) benchmark::DoNotOptimize(WeightsChecksum(env.weights.weights));
}

BENCHMARK(BM_TrajectorySend)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_TrajectoryReceive)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_WeightsSend)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_WeightsReceive)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_WeightsChecksum)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace atena

BENCHMARK_MAIN();
