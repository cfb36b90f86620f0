// The Fast DDS implementation of the channel seam (common/service/channel.h). Each endpoint uses
// the XML profiles <WireOf<T>::kProfile>_writer / _reader, so QoS lives in deploy/dds/profiles.xml.
//
// Readers: the listener only wakes the worker; taking, decoding and validation (FromWire) run in
// TryTake, on the worker's thread. The samples wait in the DDS reader's own history (KEEP_ALL where
// nothing may be lost), so there is no second queue to bound. Rejected samples are counted by
// reason (AppendRejected: rejected/<topic>/<reason>) and logged with their first problem — the
// first ten of each reason, then every power of ten, so that a peer sending garbage by the
// thousand cannot fill the disk with warnings.
#pragma once

#include <spdlog/spdlog.h>

#include <atomic>
#include <deque>
#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>
#include <fastdds/dds/core/status/SubscriptionMatchedStatus.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "common/dds/convert.h"
#include "common/dds/node.h"
#include "common/dds/weights_parts.h"
#include "common/service/channel.h"
#include "common/service/reject.h"

namespace atena::dds {

template <typename T>
class DdsWriter final : public Writer<T>, public Endpoint, public eprosima::fastdds::dds::DataWriterListener {
 public:
  using W = typename WireOf<T>::Type;

  static Result<DdsWriter*> Create(Node* node) {
    ATENA_ASSIGN_OR_RETURN(auto topic,
                           node->GetTopic(WireOf<T>::kTopic, std::make_unique<typename WireOf<T>::PubSub>()));
    std::unique_ptr<DdsWriter> w(new DdsWriter());
    w->publisher_ = node->publisher();
    const std::string profile = std::string(WireOf<T>::kProfile) + "_writer";
    w->writer_ = node->publisher()->create_datawriter_with_profile(topic, profile, w.get(),
                                                                   eprosima::fastdds::dds::StatusMask::all());
    if (w->writer_ == nullptr)
      return Status::FailedPrecondition("could not create the DDS writer for " +
                                        std::string(WireOf<T>::kTopic) + " (profile " + profile + ")");
    return node->Adopt(std::move(w));
  }

  Status Write(const T& sample) override {
    std::lock_guard<std::mutex> lock(mu_);
    if (writer_ == nullptr) return Status::FailedPrecondition("writer closed");
    if constexpr (std::is_same_v<T, WeightsMsg>) {
      const WeightsPlan plan = PlanWeightsParts(sample.weights);
      for (uint32_t p = 0; p < plan.size(); ++p) {
        WeightsPartToWire(sample, plan, p, &wire_);
        ATENA_RETURN_IF_ERROR(WriteWire());
      }
      return Status::Ok();
    } else {
      ToWire(sample, &wire_);
      return WriteWire();
    }
  }

  int matched() const override { return matched_.load(); }

  Status Flush(double timeout_s) override {
    std::lock_guard<std::mutex> lock(mu_);
    if (writer_ == nullptr) return Status::FailedPrecondition("writer closed");
    eprosima::fastrtps::Duration_t d(timeout_s);
    if (writer_->wait_for_acknowledgments(d) != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK)
      return Status::DeadlineExceeded(std::string("readers of ") + WireOf<T>::kTopic +
                                      " did not acknowledge within " + std::to_string(timeout_s) + " s");
    return Status::Ok();
  }

  void Close() override {
    std::lock_guard<std::mutex> lock(mu_);
    if (writer_ != nullptr) publisher_->delete_datawriter(writer_);
    writer_ = nullptr;
  }

  void on_publication_matched(eprosima::fastdds::dds::DataWriter*,
                              const eprosima::fastdds::dds::PublicationMatchedStatus& info) override {
    matched_.store(info.current_count);
  }

 private:
  Status WriteWire() {
    auto rc = writer_->write(&wire_, eprosima::fastrtps::rtps::InstanceHandle_t());
    if (rc != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK)
      return Status::Unavailable(std::string("DDS write on ") + WireOf<T>::kTopic + " failed (code " +
                                 std::to_string(rc()) + (rc() == 10 ? ": timeout, readers are behind" : "") +
                                 ")");
    return Status::Ok();
  }
  DdsWriter() = default;
  std::mutex mu_;
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;
  eprosima::fastdds::dds::DataWriter* writer_ = nullptr;
  W wire_;  // reused: sequences keep their capacity
  std::atomic<int> matched_{0};
};

template <typename T>
class DdsReader final : public Reader<T>, public Endpoint, public eprosima::fastdds::dds::DataReaderListener {
 public:
  using W = typename WireOf<T>::Type;

  static Result<DdsReader*> Create(Node* node) {
    ATENA_ASSIGN_OR_RETURN(auto topic,
                           node->GetTopic(WireOf<T>::kTopic, std::make_unique<typename WireOf<T>::PubSub>()));
    std::unique_ptr<DdsReader> r(new DdsReader());
    r->subscriber_ = node->subscriber();
    r->type_ = node->participant()->find_type(topic->get_type_name());
    const std::string profile = std::string(WireOf<T>::kProfile) + "_reader";
    r->reader_ = node->subscriber()->create_datareader_with_profile(
        topic, profile, r.get(), eprosima::fastdds::dds::StatusMask::all());
    if (r->reader_ == nullptr)
      return Status::FailedPrecondition("could not create the DDS reader for " +
                                        std::string(WireOf<T>::kTopic) + " (profile " + profile + ")");
    return node->Adopt(std::move(r));
  }

  std::optional<Result<Received<T>>> TryTake() override {
    std::lock_guard<std::mutex> lock(mu_);
    if (reader_ == nullptr) return std::nullopt;
    eprosima::fastdds::dds::SampleInfo info;
    for (;;) {
      const auto rc = [&] {
        TakeScope counting;  // refusals by the type support are counted for this take only
        return reader_->take_next_sample(&wire_, &info);
      }();
      if (rc != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
        if (rc != eprosima::fastrtps::types::ReturnCode_t::RETCODE_NO_DATA)
          spdlog::warn("take on {} failed (code {})", WireOf<T>::kTopic, rc());
        return std::nullopt;
      }
      if (!info.valid_data) {
        if (info.instance_state == eprosima::fastdds::dds::ALIVE_INSTANCE_STATE) continue;
        auto it = keys_.find(info.instance_handle);
        if (it == keys_.end()) continue;  // never seen alive here: nothing to withdraw
        Received<T> gone{std::move(it->second), true, {}};
        keys_.erase(it);
        return Result<Received<T>>(std::move(gone));
      }
      Reject why = Reject::kBadValue;
      if constexpr (std::is_same_v<T, WeightsMsg>) {
        auto whole = assembler_.Add(wire_, &why);
        if (!whole) continue;  // more parts to come, or a part of a superseded set
        return Deliver(std::move(*whole), info, why);
      } else {
        Result<T> m = FromWire(wire_, &why);  // before the call: `why` is read after it is set
        return Deliver(std::move(m), info, why);
      }
    }
  }

  std::optional<Result<Received<T>>> Deliver(Result<T> m, const eprosima::fastdds::dds::SampleInfo& info,
                                             Reject why) {
    if (!m.ok()) {
      rejects_.Add(why);
      const long n = rejects_.Get(why);
      if (RejectLogDue(n))
        spdlog::warn("rejected a sample on {} ({}, {} so far{}): {}", WireOf<T>::kTopic, RejectName(why), n,
                     n >= 10 ? "; further ones are counted, logged at every power of ten" : "", m.message());
      std::optional<Result<Received<T>>> out;
      if constexpr (WireOf<T>::kDeliverRejected) {
        if (auto id = RejectedIdentity(wire_))
          out = Result<Received<T>>(Received<T>{std::move(*id), false, m.message()});
      }
      if (!out) out = Result<Received<T>>(m.status());
      wire_ = W();  // a refused sample may be huge: do not keep its buffers' capacity
      return out;
    }
    KeyFromWire(wire_, &keys_[info.instance_handle]);  // for a later dispose notice
    return Result<Received<T>>(Received<T>{std::move(m).value(), false, {}});
  }

  void SetNotify(std::function<void()> notify) override {
    std::lock_guard<std::mutex> lock(notify_mu_);
    notify_ = std::move(notify);
  }

  int matched() const override { return matched_.load(); }
  // Every sample refused: by this reader's checks, or by the type support before the reader saw
  // it (too large, undecodable: Fast DDS drops those from the history silently).
  // (A sample the history had no room for is not counted here: its writer sends it again.)
  long rejected() const {
    return rejects_.Total() - rejects_.Get(Reject::kResourceLimit) + TypeRefused(true) + TypeRefused(false);
  }
  long rejected(Reject r) const {
    return rejects_.Get(r) + (r == Reject::kTooLarge ? TypeRefused(true) : 0) +
           (r == Reject::kUndecodable ? TypeRefused(false) : 0);
  }
  // ("rejected/<topic>/<reason>", count) for every reason seen, e.g. rejected/trajectory/non_finite.
  void AppendRejected(std::vector<std::pair<std::string, double>>* out) const override {
    const std::string prefix = RejectPrefix(WireOf<T>::kTopic);
    for (size_t i = 0; i < kRejectReasons; ++i)
      AddRejectCounter(out, prefix + RejectName(static_cast<Reject>(i)), rejected(static_cast<Reject>(i)));
  }
  // Bytes of Weights parts waiting for the rest of their set (0 on other topics).
  size_t assembling_bytes() const {
    std::lock_guard<std::mutex> lock(mu_);
    return assembler_.held_bytes();
  }

  void Close() override {
    std::lock_guard<std::mutex> lock(mu_);
    if (reader_ != nullptr) subscriber_->delete_datareader(reader_);
    reader_ = nullptr;
  }

  // Listener: only wakes the worker, which takes and decodes the samples in TryTake.
  // Called under notify_mu_, so that once SetNotify({}) returns no callback is running or will
  // run: a role clears it in its destructor while the reader lives on.
  void on_data_available(eprosima::fastdds::dds::DataReader*) override {
    std::lock_guard<std::mutex> lock(notify_mu_);
    if (notify_) notify_();
  }

  void on_subscription_matched(eprosima::fastdds::dds::DataReader*,
                               const eprosima::fastdds::dds::SubscriptionMatchedStatus& info) override {
    matched_.store(info.current_count);
  }

  // The history refused a sample for want of room (instances, samples per instance): a reliable
  // writer sends it again later, so nothing is lost, but a peer that opens instances by the
  // dozen shows up here (rejected/<topic>/resource_limit).
  void on_sample_rejected(eprosima::fastdds::dds::DataReader*,
                          const eprosima::fastrtps::SampleRejectedStatus& status) override {
    rejects_.Add(Reject::kResourceLimit, static_cast<long>(status.total_count_change));
  }

 private:
  DdsReader() = default;
  long TypeRefused(bool too_large) const {
    const auto* t = dynamic_cast<const typename WireOf<T>::PubSub*>(type_.get());
    if (t == nullptr) return 0;
    return too_large ? t->too_large() : t->undecodable();
  }
  mutable std::mutex mu_;
  eprosima::fastdds::dds::TypeSupport type_;  // the registered one: its refusal counters
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
  eprosima::fastdds::dds::DataReader* reader_ = nullptr;
  W wire_;  // reused: sequences keep their capacity
  std::mutex notify_mu_;
  std::map<eprosima::fastrtps::rtps::InstanceHandle_t, T> keys_;  // key fields per live instance
  WeightsAssembler assembler_;                                    // Weights only: parts → sets
  std::function<void()> notify_;
  std::atomic<int> matched_{0};
  RejectCounts rejects_;
};

}  // namespace atena::dds
