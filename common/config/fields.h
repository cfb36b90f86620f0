// Reflection over configuration messages, shared by the loader, the validator and the flags:
// dotted field paths ("learner.adaptation.lambda"), schema defaults as text, enum values as
// flags spell them, and setting a field from a flag's text by the field's type.
#pragma once

#include <google/protobuf/descriptor.h>
#include <google/protobuf/message.h>

#include <map>
#include <string>

#include "common/core/status.h"

namespace atena::config {

namespace pb = google::protobuf;

// Where each field of a configuration was set: dotted path (repeated elements: "path[i]") →
// "FILE:LINE" or "--flag". Fields left at their default have no entry.
using Origins = std::map<std::string, std::string>;

// Clears every singular scalar field of `m` (found at dotted `prefix`, e.g. "learner.") that
// `given` has no entry for: what is left is what a file or flag set. ConfigFlags::Resolve()
// fills every default, and a preset (atena+'s recipe) must tell the two apart. Repeated fields
// are kept (a list has no default to tell apart).
void KeepGiven(pb::Message* m, const std::string& prefix, const Origins& given);

// The field a dotted path names under `root`, or null when some element names no field (or a
// non-final element is not a singular message).
const pb::FieldDescriptor* FindField(const pb::Descriptor* root, const std::string& path);

// The message that holds the path's last field, created along the way.
// REQUIRES: FindField(root->GetDescriptor(), path) != nullptr.
pb::Message* MutableParent(pb::Message* root, const std::string& path);

// An enum value as flags and help texts spell it: its (atena.proto.flag_name), else its name in
// lower case ("ATENA_LOOPBACK" → "atena_loopback").
std::string FlagName(const pb::EnumValueDescriptor* v);
// "base | tent | ...": every value of the enum, as flags spell them.
std::string EnumChoices(const pb::EnumDescriptor* e);
// The value whose flag name or proto name is `text`, or null.
const pb::EnumValueDescriptor* FindEnumValue(const pb::EnumDescriptor* e, const std::string& text);

// The schema default of a singular scalar field as a flag would spell it ("" for an empty string;
// enums as FlagName). Repeated and message fields: "".
std::string DefaultText(const pb::FieldDescriptor* f);

// A scalar value as text: doubles in their shortest round-trip form.
std::string NumberText(double v);

// Sets `f` of `parent` from a flag's text, parsed by the field's type; a repeated field gets one
// element per comma-separated item (replacing what it held). Errors are InvalidArgument and name
// `flag`, the value and what was expected.
Status SetFromText(pb::Message* parent, const pb::FieldDescriptor* f, const std::string& text,
                   const std::string& flag);

}  // namespace atena::config
