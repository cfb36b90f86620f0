// The generated type supports (fastddsgen 2.3, idl/atenaPubSubTypes.*) compute an instance's key
// in a key buffer and an MD5 state that are members of the type object. A participant registers
// one type object per type and every writer and reader of that topic shares it, so a writer's
// write() (on the role's thread) and a reader's history (on Fast DDS's receive thread) run
// getKey() on the same buffers at once — seen by ThreadSanitizer in every process that both
// writes and reads Status (learner, console), and able to give a sample another instance's
// handle. KeyLocked serialises getKey().
//
// It also keeps a malformed payload from killing the process: the generated deserialize catches
// only fastcdr's NotEnoughMemoryException, so a bool byte other than 0/1 or a bad encapsulation
// header (BadParamException, found by tests/fuzz/wire_fuzz.cc), or a sequence length too large to
// allocate (std::bad_alloc, std::length_error), escaped through Fast DDS's take, or its key
// computation on the receive thread, and terminated every reader of the topic. Such a sample is
// now refused like a short one (deserialize returns false).
//
// And it refuses, before decoding, a serialized sample above the type's size limit (a 50 MB
// sequence from a hostile peer would otherwise be decoded into a second 50 MB copy), counting
// both kinds of refusal for the process's rejected/<topic>/... counters.
#pragma once

#include <atomic>
#include <cstddef>
#include <exception>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <mutex>

namespace atena::dds {

// Set while a reader takes samples: Fast DDS also decodes a keyed sample on its receive thread to
// compute its key, so a refusal counted there as well would be counted twice.
struct TakeScope {
  TakeScope() { ++depth(); }
  ~TakeScope() { --depth(); }
  TakeScope(const TakeScope&) = delete;
  TakeScope& operator=(const TakeScope&) = delete;
  static int& depth() {
    static thread_local int d = 0;
    return d;
  }
};

template <typename Generated, size_t kMaxBytes = ~size_t{0}>
class KeyLocked final : public Generated {
 public:
  static constexpr size_t kMaxSerializedBytes = kMaxBytes;

  bool getKey(void* data, eprosima::fastrtps::rtps::InstanceHandle_t* handle,
              bool force_md5 = false) override {
    std::lock_guard<std::mutex> lock(key_mu_);
    return Generated::getKey(data, handle, force_md5);
  }

  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    const bool counted = TakeScope::depth() > 0;
    if (payload->length > kMaxBytes) {
      if (counted) too_large_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    try {
      if (Generated::deserialize(payload, data)) return true;
    } catch (const std::exception&) {  // fastcdr's exceptions derive from std::exception
    }
    if (counted) undecodable_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }

  // Samples refused here while a reader took them (Fast DDS drops them from the reader's
  // history without a word).
  long too_large() const { return too_large_.load(std::memory_order_relaxed); }
  long undecodable() const { return undecodable_.load(std::memory_order_relaxed); }

 private:
  std::mutex key_mu_;
  std::atomic<long> too_large_{0}, undecodable_{0};
};

}  // namespace atena::dds
