#include "common/config/fields.h"

#include <cctype>
#include <charconv>
#include <limits>

#include "proto/config.pb.h"

namespace atena::config {

namespace {

std::vector<std::string> SplitPath(const std::string& path) {
  std::vector<std::string> parts;
  size_t pos = 0;
  for (;;) {
    const size_t dot = path.find('.', pos);
    parts.push_back(path.substr(pos, dot == std::string::npos ? std::string::npos : dot - pos));
    if (dot == std::string::npos) return parts;
    pos = dot + 1;
  }
}

std::vector<std::string> SplitList(const std::string& text) {
  std::vector<std::string> items;
  if (text.empty()) return items;
  size_t pos = 0;
  for (;;) {
    const size_t comma = text.find(',', pos);
    items.push_back(text.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos));
    if (comma == std::string::npos) return items;
    pos = comma + 1;
  }
}

template <typename T>
bool ParseWhole(const std::string& s, T* out) {
  const char* end = s.data() + s.size();
  auto [p, ec] = std::from_chars(s.data(), end, *out);
  return ec == std::errc() && p == end && !s.empty();
}

std::string Quoted(const std::string& s) { return "'" + s + "'"; }

// One element of `f` from text; `append` for repeated fields.
Status SetOne(pb::Message* m, const pb::FieldDescriptor* f, const std::string& text,
              const std::string& flag) {
  const pb::Reflection* r = m->GetReflection();
  const bool rep = f->is_repeated();
  auto bad = [&](const char* what) {
    return Status::InvalidArgument(flag + ": " + Quoted(text) + " is not " + what);
  };
  switch (f->cpp_type()) {
    case pb::FieldDescriptor::CPPTYPE_INT32: {
      int32_t v;
      if (!ParseWhole(text, &v)) return bad("a whole number (32-bit)");
      rep ? r->AddInt32(m, f, v) : r->SetInt32(m, f, v);
      return Status::Ok();
    }
    case pb::FieldDescriptor::CPPTYPE_INT64: {
      int64_t v;
      if (!ParseWhole(text, &v)) return bad("a whole number");
      rep ? r->AddInt64(m, f, v) : r->SetInt64(m, f, v);
      return Status::Ok();
    }
    case pb::FieldDescriptor::CPPTYPE_UINT32: {
      uint32_t v;
      if (!ParseWhole(text, &v)) return bad("a whole number >= 0 (32-bit)");
      rep ? r->AddUInt32(m, f, v) : r->SetUInt32(m, f, v);
      return Status::Ok();
    }
    case pb::FieldDescriptor::CPPTYPE_UINT64: {
      uint64_t v;
      if (!ParseWhole(text, &v)) return bad("a whole number >= 0");
      rep ? r->AddUInt64(m, f, v) : r->SetUInt64(m, f, v);
      return Status::Ok();
    }
    case pb::FieldDescriptor::CPPTYPE_DOUBLE: {
      double v;
      if (!ParseWhole(text, &v)) return bad("a number");
      rep ? r->AddDouble(m, f, v) : r->SetDouble(m, f, v);
      return Status::Ok();
    }
    case pb::FieldDescriptor::CPPTYPE_FLOAT: {
      float v;
      if (!ParseWhole(text, &v)) return bad("a number");
      rep ? r->AddFloat(m, f, v) : r->SetFloat(m, f, v);
      return Status::Ok();
    }
    case pb::FieldDescriptor::CPPTYPE_BOOL: {
      bool v;
      if (text == "true" || text == "1")
        v = true;
      else if (text == "false" || text == "0")
        v = false;
      else
        return bad("true or false");
      rep ? r->AddBool(m, f, v) : r->SetBool(m, f, v);
      return Status::Ok();
    }
    case pb::FieldDescriptor::CPPTYPE_ENUM: {
      const pb::EnumValueDescriptor* v = FindEnumValue(f->enum_type(), text);
      if (v == nullptr)
        return Status::InvalidArgument(flag + ": " + Quoted(text) + " is not one of " +
                                       EnumChoices(f->enum_type()));
      rep ? r->AddEnum(m, f, v) : r->SetEnum(m, f, v);
      return Status::Ok();
    }
    case pb::FieldDescriptor::CPPTYPE_STRING:
      rep ? r->AddString(m, f, text) : r->SetString(m, f, text);
      return Status::Ok();
    case pb::FieldDescriptor::CPPTYPE_MESSAGE:
      break;
  }
  return Status::Internal(flag + ": field " + f->full_name() + " cannot be set from a flag");
}

}  // namespace

const pb::FieldDescriptor* FindField(const pb::Descriptor* root, const std::string& path) {
  const pb::Descriptor* d = root;
  const pb::FieldDescriptor* f = nullptr;
  for (const std::string& part : SplitPath(path)) {
    if (d == nullptr) return nullptr;  // a scalar or repeated field before the end
    f = d->FindFieldByName(part);
    if (f == nullptr) return nullptr;
    d = f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE && !f->is_repeated() ? f->message_type()
                                                                                   : nullptr;
  }
  return f;
}

pb::Message* MutableParent(pb::Message* root, const std::string& path) {
  pb::Message* m = root;
  const auto parts = SplitPath(path);
  for (size_t i = 0; i + 1 < parts.size(); ++i)
    m = m->GetReflection()->MutableMessage(m, m->GetDescriptor()->FindFieldByName(parts[i]));
  return m;
}

std::string FlagName(const pb::EnumValueDescriptor* v) {
  const auto& opts = v->options();
  if (opts.HasExtension(proto::flag_name)) return opts.GetExtension(proto::flag_name);
  std::string s = v->name();
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string EnumChoices(const pb::EnumDescriptor* e) {
  std::string out;
  for (int i = 0; i < e->value_count(); ++i) out += (i ? " | " : "") + FlagName(e->value(i));
  return out;
}

const pb::EnumValueDescriptor* FindEnumValue(const pb::EnumDescriptor* e, const std::string& text) {
  for (int i = 0; i < e->value_count(); ++i)
    if (FlagName(e->value(i)) == text || e->value(i)->name() == text) return e->value(i);
  return nullptr;
}

std::string NumberText(double v) {
  char buf[64];
  auto [p, ec] = std::to_chars(buf, buf + sizeof buf, v);
  return ec == std::errc() ? std::string(buf, p) : std::to_string(v);
}

std::string DefaultText(const pb::FieldDescriptor* f) {
  if (f->is_repeated()) return "";
  switch (f->cpp_type()) {
    case pb::FieldDescriptor::CPPTYPE_INT32:
      return std::to_string(f->default_value_int32());
    case pb::FieldDescriptor::CPPTYPE_INT64:
      return std::to_string(f->default_value_int64());
    case pb::FieldDescriptor::CPPTYPE_UINT32:
      return std::to_string(f->default_value_uint32());
    case pb::FieldDescriptor::CPPTYPE_UINT64:
      return std::to_string(f->default_value_uint64());
    case pb::FieldDescriptor::CPPTYPE_DOUBLE:
      return NumberText(f->default_value_double());
    case pb::FieldDescriptor::CPPTYPE_FLOAT:
      return NumberText(f->default_value_float());
    case pb::FieldDescriptor::CPPTYPE_BOOL:
      return f->default_value_bool() ? "true" : "false";
    case pb::FieldDescriptor::CPPTYPE_ENUM:
      return FlagName(f->default_value_enum());
    case pb::FieldDescriptor::CPPTYPE_STRING:
      return f->default_value_string();
    case pb::FieldDescriptor::CPPTYPE_MESSAGE:
      break;
  }
  return "";
}

Status SetFromText(pb::Message* parent, const pb::FieldDescriptor* f, const std::string& text,
                   const std::string& flag) {
  if (!f->is_repeated()) return SetOne(parent, f, text, flag);
  parent->GetReflection()->ClearField(parent, f);
  for (const std::string& item : SplitList(text)) ATENA_RETURN_IF_ERROR(SetOne(parent, f, item, flag));
  return Status::Ok();
}

void KeepGiven(pb::Message* m, const std::string& prefix, const Origins& given) {
  const auto* d = m->GetDescriptor();
  const auto* r = m->GetReflection();
  for (int i = 0; i < d->field_count(); ++i) {
    const auto* f = d->field(i);
    const std::string path = prefix + f->name();
    if (f->is_repeated()) continue;
    if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
      if (r->HasField(*m, f)) KeepGiven(r->MutableMessage(m, f), path + ".", given);
    } else if (!given.count(path)) {
      r->ClearField(m, f);
    }
  }
}

}  // namespace atena::config
