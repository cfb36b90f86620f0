// A hostile (or broken) peer for end-to-end tests: a plain participant that publishes malformed
// samples of every wire type on the service's topics. Two kinds of sample:
//   - typed: the real type with bad content (wrong sizes, non-finite values, unknown schema
//     version, ill-formed UTF-8, empty ids, a checksum that does not match, a shape no model has,
//     ids of episodes nobody sent, a 50 MB sequence);
//   - raw: bytes that are no sample of the type at all (garbage after a valid header, a real
//     sample cut in half), from a second participant that registers a type of the same name
//     whose serialize writes the bytes as given.
// Every sample is refused by a correct receiver, and each kind names the reason it should be
// counted under (rejected/<topic>/<reason>). Writers are RELIABLE + KEEP_ALL, so on topics whose
// readers keep everything (KEEP_ALL) every sample sent is one refusal counted.
#pragma once

#include <chrono>
#include <cstdio>
#include <cstring>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "common/dds/convert.h"
#include "common/dds/node.h"
#include "common/dds/weights_parts.h"
#include "common/service/reject.h"
#include "tests/support/hostile_samples.h"

namespace atena::testing {

namespace hostile_detail {

namespace fdds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;

// Bytes as a sample, and the instance they claim to be.
struct RawSample {
  std::vector<uint8_t> bytes;
  uint8_t key = 0;
};

class RawType final : public fdds::TopicDataType {
 public:
  explicit RawType(const std::string& name) {
    setName(name.c_str());
    m_typeSize = 64;  // nothing is preallocated from it (the writers reserve per sample)
    m_isGetKeyDefined = true;
  }
  bool serialize(void* data, rtps::SerializedPayload_t* payload) override {
    const auto* s = static_cast<const RawSample*>(data);
    if (payload->max_size < s->bytes.size()) payload->reserve(static_cast<uint32_t>(s->bytes.size()));
    std::memcpy(payload->data, s->bytes.data(), s->bytes.size());
    payload->length = static_cast<uint32_t>(s->bytes.size());
    return true;
  }
  bool deserialize(rtps::SerializedPayload_t*, void*) override { return false; }
  std::function<uint32_t()> getSerializedSizeProvider(void* data) override {
    const auto n = static_cast<uint32_t>(static_cast<const RawSample*>(data)->bytes.size());
    return [n] { return n; };
  }
  void* createData() override { return new RawSample(); }
  void deleteData(void* data) override { delete static_cast<RawSample*>(data); }
  bool getKey(void* data, rtps::InstanceHandle_t* handle, bool) override {
    std::memset(handle->value, 0, sizeof(handle->value));
    handle->value[0] = 0xee;
    handle->value[1] = static_cast<const RawSample*>(data)->key;
    return true;
  }
};

// Keeps everything until acknowledged, and offers every durability a reader may ask for.
inline fdds::DataWriterQos FloodQos() {
  fdds::DataWriterQos q = fdds::DATAWRITER_QOS_DEFAULT;
  q.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  q.reliability().max_blocking_time = eprosima::fastrtps::Duration_t(0, 200000000);
  q.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
  q.history().kind = fdds::KEEP_ALL_HISTORY_QOS;
  // Enough to hold a whole flood for readers that join later (TRANSIENT_LOCAL).
  q.resource_limits().max_samples = 1 << 20;
  q.resource_limits().max_instances = 64;
  q.resource_limits().max_samples_per_instance = 1 << 14;
  q.resource_limits().allocated_samples = 16;
  q.endpoint().history_memory_policy = rtps::DYNAMIC_RESERVE_MEMORY_MODE;
  // A 50 MB sample is ~800 fragments sent in one burst, most of them lost in the receiver's
  // socket buffer; with the default 3 s heartbeat each repair round waited that long.
  // (20 ms and no NACK delay turned the repair of three readers' 50 MB samples into a resend
  // storm that starved a 2-core machine for minutes.)
  q.reliable_writer_qos().times.heartbeatPeriod = eprosima::fastrtps::Duration_t(0, 100000000);
  return q;
}

// write() until it is taken (a full KEEP_ALL history refuses for a while), or the deadline.
inline bool WriteUntil(fdds::DataWriter* w, void* sample, std::chrono::steady_clock::time_point deadline) {
  for (;;) {
    if (w->write(sample, rtps::InstanceHandle_t()) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK)
      return true;
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

}  // namespace hostile_detail

class HostilePublisher {
 public:
  // "<topic short name>/<reason>" → samples sent that should be refused for that reason.
  using Counts = std::map<std::string, long>;
  // Two participants on `domain` (typed and raw), plain, loopback like every test participant.
  static std::unique_ptr<HostilePublisher> Create(int domain) {
    std::unique_ptr<HostilePublisher> h(new HostilePublisher());
    dds::NodeOptions o;
    o.domain_id = domain;
    o.profiles_file = std::string(ATENA_SOURCE_DIR) + "/deploy/dds/profiles.xml";
    auto typed = dds::Node::Create(o);
    auto raw = dds::Node::Create(o);
    if (!typed.ok() || !raw.ok()) return nullptr;
    h->typed_ = std::move(typed).value();
    h->raw_ = std::move(raw).value();
    return h;
  }
  ~HostilePublisher() {
    for (auto& [node, w] : writers_) node->publisher()->delete_datawriter(w);
  }

  // Sends `per_type` samples of type T, cycling through `kinds` and the two raw kinds (garbage,
  // truncated `base`); `huge` of them carry a 50 MB payload made by `make_huge`. Instance keys
  // cycle through 8 values, so the receivers' instance tables are not exhausted.
  // With `await_readers` false the samples wait in the writer's history for readers that join
  // later (the writers are TRANSIENT_LOCAL), instead of waiting here for a reader to appear.
  // With `pace` > 0, every `pace` samples wait until the readers have them: a burst larger than a
  // reader's history (KEEP_ALL, 1,024 per instance) is refused and sent again and again, which
  // floods the reader's receive thread rather than its checks: pacing keeps the flood a test of
  // the checks.
  template <typename T>
  bool Flood(const HostileSet<typename dds::WireOf<T>::Type>& set, long per_type, int huge,
             bool await_readers = true, long pace = 0, double deadline_s = 300) {
    using W = typename dds::WireOf<T>::Type;
    const W& base = set.base;
    const auto& kinds = set.kinds;
    namespace hd = hostile_detail;
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                               std::chrono::duration<double>(deadline_s));
    typename dds::WireOf<T>::PubSub genuine;
    auto& pair = by_topic_[dds::WireOf<T>::kTopic];
    if (pair.first == nullptr) {
      pair.first =
          Writer(typed_.get(), dds::WireOf<T>::kTopic, std::make_unique<typename dds::WireOf<T>::PubSub>());
      pair.second =
          Writer(raw_.get(), dds::WireOf<T>::kTopic, std::make_unique<hd::RawType>(genuine.getName()));
      if (pair.first == nullptr || pair.second == nullptr) return false;
      if (await_readers) WaitMatched(pair.first, pair.second, deadline);
    }
    auto* tw = pair.first;
    auto* rw = pair.second;
    const std::string topic = std::string(dds::WireOf<T>::kTopic).substr(6);  // past "atena/"
    // Raw bytes: a valid encapsulation header and schema version, then a string length of 2 GB.
    hd::RawSample garbage;
    garbage.bytes = {0x00, 0x01, 0x00, 0x00, 0x03, 0x00, 0x00, 0x00,
                     0xf0, 0xff, 0xff, 0x7f, 'x',  'y',  'z',  0};
    hd::RawSample truncated;
    {
      W copy = base;
      eprosima::fastrtps::rtps::SerializedPayload_t p(genuine.getSerializedSizeProvider(&copy)());
      genuine.serialize(&copy, &p);
      truncated.bytes.assign(p.data, p.data + p.length / 2);
    }
    const long cycle = static_cast<long>(kinds.size()) + 2;
    const auto t_start = std::chrono::steady_clock::now();
    for (long i = 0; i < per_type; ++i) {
      const long k = i % cycle;
      const auto key = static_cast<uint8_t>(i % 8);
      bool ok = true;
      if (k >= static_cast<long>(kinds.size())) {
        hd::RawSample& r = k == cycle - 1 ? garbage : truncated;
        r.key = key;
        ok = hd::WriteUntil(rw, &r, deadline);
        if (ok) ++sent_[topic + "/" + RejectName(Reject::kUndecodable)];
      } else {
        W w = base;
        Rekey(&w, key);
        kinds[static_cast<size_t>(k)].apply(&w);
        ok = hd::WriteUntil(tw, &w, deadline);
        if (ok) ++sent_[topic + "/" + RejectName(kinds[static_cast<size_t>(k)].reason)];
      }
      if (!ok) return false;
      if (pace > 0 && (i + 1) % pace == 0) {
        tw->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(deadline_s));
        rw->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(deadline_s));
      }
    }
    const auto t_small = std::chrono::steady_clock::now();
    for (int i = 0; i < huge; ++i) {
      W w = base;
      Rekey(&w, static_cast<uint8_t>(i % 8));
      set.make_huge(&w);
      if (!hd::WriteUntil(tw, &w, deadline)) return false;
      ++sent_[topic + "/" + RejectName(Reject::kTooLarge)];
      tw->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(deadline_s));  // one 50 MB at a time
    }
    // Everything delivered (the writers stay, and the last samples must not wait behind a new flood).
    const bool acked = tw->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(deadline_s)) ==
                           eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK &&
                       rw->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(deadline_s)) ==
                           eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK;
    const auto t_end = std::chrono::steady_clock::now();
    std::printf("hostile: %-13s %ld samples %.1f s, %d of 50 MB %.1f s\n", topic.c_str(), per_type,
                std::chrono::duration<double>(t_small - t_start).count(), huge,
                std::chrono::duration<double>(t_end - t_small).count());
    std::fflush(stdout);
    return acked;
  }

  const Counts& sent() const { return sent_; }

 private:
  HostilePublisher() = default;

  eprosima::fastdds::dds::DataWriter* Writer(dds::Node* node, const char* topic,
                                             std::unique_ptr<eprosima::fastdds::dds::TopicDataType> type) {
    auto t = node->GetTopic(topic, std::move(type));
    if (!t.ok()) return nullptr;
    auto* w = node->publisher()->create_datawriter(*t, hostile_detail::FloodQos());
    if (w != nullptr) writers_.emplace_back(node, w);
    return w;
  }

  static void WaitMatched(eprosima::fastdds::dds::DataWriter* a, eprosima::fastdds::dds::DataWriter* b,
                          std::chrono::steady_clock::time_point deadline) {
    auto matched = [](eprosima::fastdds::dds::DataWriter* w) {
      eprosima::fastdds::dds::PublicationMatchedStatus st;
      w->get_publication_matched_status(st);
      return st.current_count;
    };
    while ((matched(a) == 0 || matched(b) == 0) && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    std::this_thread::sleep_for(std::chrono::milliseconds(200));  // every reader, not only the first
  }

  // The instance a typed sample claims (its key fields), one of 8 per topic.
  static void Rekey(wire::Trajectory* w, uint8_t k) { w->agent_id("intruder-" + std::to_string(k)); }
  static void Rekey(wire::Label* w, uint8_t k) { w->labeler_id("intruder-" + std::to_string(k)); }
  static void Rekey(wire::LabelAck* w, uint8_t k) { w->labeler_id("intruder-" + std::to_string(k)); }
  static void Rekey(wire::LabelRequest* w, uint8_t k) { w->slot(k); }
  static void Rekey(wire::Weights* w, uint8_t k) {
    if (k != 0) w->model_id("intruder-model-" + std::to_string(k));
  }
  static void Rekey(wire::EpisodeAck*, uint8_t) {}  // always the victim's id: that is the point
  static void Rekey(wire::Status* w, uint8_t k) { w->id("intruder-" + std::to_string(k)); }
  static void Rekey(wire::HouseMemory* w, uint8_t k) { w->writer_id("intruder-" + std::to_string(k)); }

  std::unique_ptr<dds::Node> typed_, raw_;
  std::vector<std::pair<dds::Node*, eprosima::fastdds::dds::DataWriter*>> writers_;
  std::map<std::string, std::pair<eprosima::fastdds::dds::DataWriter*, eprosima::fastdds::dds::DataWriter*>>
      by_topic_;
  Counts sent_;
};

}  // namespace atena::testing
