#include "common/config/validate.h"

#include <cmath>

#include "proto/config.pb.h"

namespace atena::config {

namespace {

// The value of element `i` (-1: singular) of a numeric field, as a double, and as text.
bool NumberOf(const pb::Message& m, const pb::FieldDescriptor* f, int i, double* v, std::string* text) {
  const pb::Reflection* r = m.GetReflection();
  const bool rep = i >= 0;
  switch (f->cpp_type()) {
    case pb::FieldDescriptor::CPPTYPE_INT32: {
      const int32_t x = rep ? r->GetRepeatedInt32(m, f, i) : r->GetInt32(m, f);
      *v = x, *text = std::to_string(x);
      return true;
    }
    case pb::FieldDescriptor::CPPTYPE_INT64: {
      const int64_t x = rep ? r->GetRepeatedInt64(m, f, i) : r->GetInt64(m, f);
      *v = static_cast<double>(x), *text = std::to_string(x);
      return true;
    }
    case pb::FieldDescriptor::CPPTYPE_UINT32: {
      const uint32_t x = rep ? r->GetRepeatedUInt32(m, f, i) : r->GetUInt32(m, f);
      *v = x, *text = std::to_string(x);
      return true;
    }
    case pb::FieldDescriptor::CPPTYPE_UINT64: {
      const uint64_t x = rep ? r->GetRepeatedUInt64(m, f, i) : r->GetUInt64(m, f);
      *v = static_cast<double>(x), *text = std::to_string(x);
      return true;
    }
    case pb::FieldDescriptor::CPPTYPE_DOUBLE:
      *v = rep ? r->GetRepeatedDouble(m, f, i) : r->GetDouble(m, f);
      *text = NumberText(*v);
      return true;
    case pb::FieldDescriptor::CPPTYPE_FLOAT:
      *v = rep ? r->GetRepeatedFloat(m, f, i) : r->GetFloat(m, f);
      *text = NumberText(*v);
      return true;
    default:
      return false;
  }
}

// What the value breaks ("must be <= 1"), or "".
std::string Broken(const pb::FieldDescriptor* f, double v) {
  const auto& o = f->options();
  const bool floating = f->cpp_type() == pb::FieldDescriptor::CPPTYPE_DOUBLE ||
                        f->cpp_type() == pb::FieldDescriptor::CPPTYPE_FLOAT;
  if (floating && !std::isfinite(v)) return "must be a finite number";
  if (o.HasExtension(proto::min) && !(v >= o.GetExtension(proto::min)))
    return "must be >= " + NumberText(o.GetExtension(proto::min));
  if (o.HasExtension(proto::max) && !(v <= o.GetExtension(proto::max)))
    return "must be <= " + NumberText(o.GetExtension(proto::max));
  if (o.HasExtension(proto::min_exclusive) && !(v > o.GetExtension(proto::min_exclusive)))
    return "must be > " + NumberText(o.GetExtension(proto::min_exclusive));
  if (o.HasExtension(proto::max_exclusive) && !(v < o.GetExtension(proto::max_exclusive)))
    return "must be < " + NumberText(o.GetExtension(proto::max_exclusive));
  return "";
}

Status Refuse(const Origins& origins, const std::string& path, const std::string& field_path,
              const std::string& value, const std::string& rule) {
  auto it = origins.find(path);
  if (it == origins.end()) it = origins.find(field_path);
  const std::string where = it == origins.end() ? "" : it->second + ": ";
  return Status::InvalidArgument(where + path + ": value " + value + " " + rule);
}

Status Walk(const pb::Message& m, const Origins& origins, const std::string& prefix) {
  const pb::Reflection* r = m.GetReflection();
  std::vector<const pb::FieldDescriptor*> fields;
  r->ListFields(m, &fields);
  for (const pb::FieldDescriptor* f : fields) {
    const std::string path = prefix + f->name();
    const int n = f->is_repeated() ? r->FieldSize(m, f) : 1;
    for (int k = 0; k < n; ++k) {
      const int i = f->is_repeated() ? k : -1;
      const std::string elem = f->is_repeated() ? path + "[" + std::to_string(k) + "]" : path;
      if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
        ATENA_RETURN_IF_ERROR(
            Walk(i < 0 ? r->GetMessage(m, f) : r->GetRepeatedMessage(m, f, i), origins, elem + "."));
        continue;
      }
      if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_STRING) {
        const std::string s = i < 0 ? r->GetString(m, f) : r->GetRepeatedString(m, f, i);
        if (s.empty() && f->options().GetExtension(proto::non_empty))
          return Refuse(origins, elem, path, "\"\"", "must not be empty");
        continue;
      }
      double v;
      std::string text;
      if (!NumberOf(m, f, i, &v, &text)) continue;
      const std::string rule = Broken(f, v);
      if (!rule.empty()) return Refuse(origins, elem, path, text, rule);
    }
  }
  return Status::Ok();
}

}  // namespace

Status ValidateRanges(const pb::Message& m, const Origins& origins) { return Walk(m, origins, ""); }

}  // namespace atena::config
