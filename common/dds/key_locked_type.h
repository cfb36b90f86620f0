// The generated type supports (fastddsgen 2.3, idl/atenaPubSubTypes.*) compute an instance's key
// in a key buffer and an MD5 state that are members of the type object. A participant registers
// one type object per type and every writer and reader of that topic shares it, so a writer's
// write() (on the role's thread) and a reader's history (on Fast DDS's receive thread) run
// getKey() on the same buffers at once — seen by ThreadSanitizer in every process that both
// writes and reads Status (learner, console), and able to give a sample another instance's
// handle. KeyLocked serialises getKey(); everything else is the generated code as it is.
#pragma once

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

 private:
  std::mutex key_mu_;
};

}  // namespace atena::dds
