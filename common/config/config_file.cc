#include "common/config/config_file.h"

#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/text_format.h>

#include <algorithm>
#include <cctype>
#include <filesystem>

#include "common/core/json_file.h"
#include "common/core/label.h"

namespace atena::config {

namespace {

using pb::TextFormat;

// The identifier before the ':' that precedes `column` on `line_text`, or "": the field whose
// value the parser refused ("lambda: abc" → "lambda"). Protobuf's own message for a wrong type
// ("Expected double, got: abc") does not name it.
std::string FieldBefore(const std::string& line_text, int column) {
  std::string s = line_text.substr(0, std::min<size_t>(std::max(column, 0), line_text.size()));
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.pop_back();
  if (s.empty() || s.back() != ':') return "";
  s.pop_back();
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.pop_back();
  size_t b = s.size();
  while (b > 0 && (std::isalnum(static_cast<unsigned char>(s[b - 1])) || s[b - 1] == '_')) --b;
  return s.substr(b);
}

class Collector : public pb::io::ErrorCollector {
 public:
  Collector(const std::string& name, const std::string& text) : name_(name) {
    size_t pos = 0;
    for (;;) {
      const size_t nl = text.find('\n', pos);
      lines_.push_back(text.substr(pos, nl == std::string::npos ? std::string::npos : nl - pos));
      if (nl == std::string::npos) break;
      pos = nl + 1;
    }
  }
  void AddError(int line, pb::io::ColumnNumber column, const std::string& message) override {
    if (!first_.empty()) return;  // the first error is the cause; later ones follow from it
    std::string where = name_ + ":" + std::to_string(line + 1) + ":" + std::to_string(column + 1) + ": ";
    const std::string field =
        line >= 0 && line < static_cast<int>(lines_.size()) ? FieldBefore(lines_[line], column) : "";
    if (!field.empty() && message.find("\"" + field + "\"") == std::string::npos)
      where += "field \"" + field + "\": ";
    first_ = where + message;
  }
  const std::string& first() const { return first_; }

 private:
  std::string name_;
  std::vector<std::string> lines_;
  std::string first_;
};

void CollectOrigins(const pb::Message& m, const TextFormat::ParseInfoTree& tree, const std::string& name,
                    const std::string& prefix, Origins* out) {
  const pb::Reflection* r = m.GetReflection();
  std::vector<const pb::FieldDescriptor*> fields;
  r->ListFields(m, &fields);
  for (const pb::FieldDescriptor* f : fields) {
    const std::string path = prefix + f->name();
    const bool msg = f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE;
    if (!f->is_repeated()) {
      const auto loc = tree.GetLocation(f, -1);
      if (loc.line >= 0) (*out)[path] = name + ":" + std::to_string(loc.line + 1);
      if (msg)
        if (const auto* sub = tree.GetTreeForNested(f, -1))
          CollectOrigins(r->GetMessage(m, f), *sub, name, path + ".", out);
      continue;
    }
    std::string where;  // the list syntax "[a, b]" records only its first element's location
    for (int i = 0; i < r->FieldSize(m, f); ++i) {
      const auto loc = tree.GetLocation(f, i);
      if (loc.line >= 0) where = name + ":" + std::to_string(loc.line + 1);
      if (where.empty()) continue;
      if (!out->count(path)) (*out)[path] = where;
      (*out)[path + "[" + std::to_string(i) + "]"] = where;
      if (msg)
        if (const auto* sub = tree.GetTreeForNested(f, i))
          CollectOrigins(r->GetRepeatedMessage(m, f, i), *sub, name, path + "[" + std::to_string(i) + "].",
                         out);
    }
  }
}

}  // namespace

namespace {
// An element of a path list may carry a label, "NAME=PATH" (data.episodes: SPLIT=FILE); only its
// path is made relative to `dir`.
std::string ResolveLabelled(const std::string& v, const std::filesystem::path& dir) {
  const auto [label, path] = SplitLabel(v);
  if (path.empty() || std::filesystem::path(path).is_absolute()) return v;
  return (label.empty() ? "" : label + "=") + (dir / path).lexically_normal().string();
}
}  // namespace

void ResolveRelativePaths(pb::Message* m, const std::filesystem::path& dir) {
  const pb::Reflection* r = m->GetReflection();
  std::vector<const pb::FieldDescriptor*> fields;
  r->ListFields(*m, &fields);
  for (const pb::FieldDescriptor* f : fields) {
    if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
      if (f->is_repeated())
        for (int i = 0; i < r->FieldSize(*m, f); ++i)
          ResolveRelativePaths(r->MutableRepeatedMessage(m, f, i), dir);
      else
        ResolveRelativePaths(r->MutableMessage(m, f), dir);
      continue;
    }
    if (f->cpp_type() != pb::FieldDescriptor::CPPTYPE_STRING || !f->options().GetExtension(proto::path))
      continue;
    if (f->is_repeated()) {
      for (int i = 0; i < r->FieldSize(*m, f); ++i)
        r->SetRepeatedString(m, f, i, ResolveLabelled(r->GetRepeatedString(*m, f, i), dir));
      continue;
    }
    const std::string v = r->GetString(*m, f);
    if (v.empty() || std::filesystem::path(v).is_absolute()) continue;
    r->SetString(m, f, (dir / v).lexically_normal().string());
  }
}

Status ParseConfigText(const std::string& text, const std::string& name, pb::Message* out, Origins* origins) {
  Collector errors(name, text);
  TextFormat::ParseInfoTree tree;
  TextFormat::Parser parser;
  parser.RecordErrorsTo(&errors);
  parser.WriteLocationsTo(&tree);
  out->Clear();
  if (!parser.ParseFromString(text, out))
    return Status::InvalidArgument(errors.first().empty() ? name + ": not a valid configuration"
                                                          : errors.first());
  if (origins != nullptr) CollectOrigins(*out, tree, name, "", origins);
  return Status::Ok();
}

Status LoadConfigFile(const std::string& path, proto::Deployment* out, Origins* origins) {
  ATENA_ASSIGN_OR_RETURN_WITH(auto text, ReadTextFile(path), "--config");
  ATENA_RETURN_IF_ERROR(ParseConfigText(text, path, out, origins));
  ResolveRelativePaths(out, std::filesystem::path(path).parent_path());
  return Status::Ok();
}

void FillDefaults(pb::Message* m) {
  const pb::Descriptor* d = m->GetDescriptor();
  const pb::Reflection* r = m->GetReflection();
  for (int i = 0; i < d->field_count(); ++i) {
    const pb::FieldDescriptor* f = d->field(i);
    if (f->is_repeated()) continue;
    switch (f->cpp_type()) {
      case pb::FieldDescriptor::CPPTYPE_MESSAGE:
        FillDefaults(r->MutableMessage(m, f));
        break;
      case pb::FieldDescriptor::CPPTYPE_INT32:
        if (!r->HasField(*m, f)) r->SetInt32(m, f, f->default_value_int32());
        break;
      case pb::FieldDescriptor::CPPTYPE_INT64:
        if (!r->HasField(*m, f)) r->SetInt64(m, f, f->default_value_int64());
        break;
      case pb::FieldDescriptor::CPPTYPE_UINT32:
        if (!r->HasField(*m, f)) r->SetUInt32(m, f, f->default_value_uint32());
        break;
      case pb::FieldDescriptor::CPPTYPE_UINT64:
        if (!r->HasField(*m, f)) r->SetUInt64(m, f, f->default_value_uint64());
        break;
      case pb::FieldDescriptor::CPPTYPE_DOUBLE:
        if (!r->HasField(*m, f)) r->SetDouble(m, f, f->default_value_double());
        break;
      case pb::FieldDescriptor::CPPTYPE_FLOAT:
        if (!r->HasField(*m, f)) r->SetFloat(m, f, f->default_value_float());
        break;
      case pb::FieldDescriptor::CPPTYPE_BOOL:
        if (!r->HasField(*m, f)) r->SetBool(m, f, f->default_value_bool());
        break;
      case pb::FieldDescriptor::CPPTYPE_ENUM:
        if (!r->HasField(*m, f)) r->SetEnum(m, f, f->default_value_enum());
        break;
      case pb::FieldDescriptor::CPPTYPE_STRING:
        if (!r->HasField(*m, f)) r->SetString(m, f, f->default_value_string());
        break;
    }
  }
}

void KeepSections(proto::Deployment* d, const std::vector<std::string>& sections) {
  const pb::Descriptor* desc = d->GetDescriptor();
  for (int i = 0; i < desc->field_count(); ++i) {
    const pb::FieldDescriptor* f = desc->field(i);
    if (f->cpp_type() != pb::FieldDescriptor::CPPTYPE_MESSAGE) continue;
    if (std::find(sections.begin(), sections.end(), f->name()) == sections.end())
      d->GetReflection()->ClearField(d, f);
  }
}

std::string ConfigText(const pb::Message& m) {
  TextFormat::Printer printer;
  printer.SetUseShortRepeatedPrimitives(true);
  std::string out;
  printer.PrintToString(m, &out);
  return out;
}

}  // namespace atena::config
