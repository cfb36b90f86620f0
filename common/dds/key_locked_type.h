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
#pragma once

#include <exception>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <mutex>

namespace atena::dds {

template <typename Generated>
class KeyLocked final : public Generated {
 public:
  bool getKey(void* data, eprosima::fastrtps::rtps::InstanceHandle_t* handle,
              bool force_md5 = false) override {
    std::lock_guard<std::mutex> lock(key_mu_);
    return Generated::getKey(data, handle, force_md5);
  }

  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    try {
      return Generated::deserialize(payload, data);
    } catch (const std::exception&) {  // fastcdr's exceptions derive from std::exception
      return false;
    }
  }

 private:
  std::mutex key_mu_;
};

}  // namespace atena::dds
