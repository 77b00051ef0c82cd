#include "evo/spec_rules.hpp"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace evo {
namespace {

using google::protobuf::Descriptor;
using google::protobuf::FieldDescriptor;
using google::protobuf::Message;
using google::protobuf::Reflection;

void collect(const Descriptor* d, const std::string& prefix, std::vector<const FieldDescriptor*>& parents,
             std::vector<SpecField>& out) {
  for (int i = 0; i < d->field_count(); ++i) {
    const FieldDescriptor* f = d->field(i);
    const std::string path = prefix + f->name();
    if (f->cpp_type() == FieldDescriptor::CPPTYPE_MESSAGE && !f->is_repeated()) {
      parents.push_back(f);
      collect(f->message_type(), path + ".", parents, out);
      parents.pop_back();
    } else if (f->options().HasExtension(v1::rule)) {
      out.push_back({path, parents, f, &f->options().GetExtension(v1::rule)});
    }
  }
}

// The message that holds the field, for reading (an unset one reads as its default instance).
const Message& holder(const v1::JobSpec& spec, const SpecField& f) {
  const Message* m = &spec;
  for (const FieldDescriptor* p : f.parents) m = &m->GetReflection()->GetMessage(*m, p);
  return *m;
}

Message& mutable_holder(v1::JobSpec& spec, const SpecField& f) {
  Message* m = &spec;
  for (const FieldDescriptor* p : f.parents) m = m->GetReflection()->MutableMessage(m, p);
  return *m;
}

bool is_number(const FieldDescriptor* f) {
  switch (f->cpp_type()) {
    case FieldDescriptor::CPPTYPE_INT32:
    case FieldDescriptor::CPPTYPE_INT64:
    case FieldDescriptor::CPPTYPE_UINT32:
    case FieldDescriptor::CPPTYPE_UINT64:
    case FieldDescriptor::CPPTYPE_FLOAT:
    case FieldDescriptor::CPPTYPE_DOUBLE:
      return true;
    default:
      return false;
  }
}

// A number field's value as a double (exact for every float and for integers below 2^53).
double number_of(const Message& m, const FieldDescriptor* f) {
  const Reflection* r = m.GetReflection();
  switch (f->cpp_type()) {
    case FieldDescriptor::CPPTYPE_INT32:
      return r->GetInt32(m, f);
    case FieldDescriptor::CPPTYPE_INT64:
      return static_cast<double>(r->GetInt64(m, f));
    case FieldDescriptor::CPPTYPE_UINT32:
      return r->GetUInt32(m, f);
    case FieldDescriptor::CPPTYPE_UINT64:
      return static_cast<double>(r->GetUInt64(m, f));
    case FieldDescriptor::CPPTYPE_FLOAT:
      return r->GetFloat(m, f);
    case FieldDescriptor::CPPTYPE_DOUBLE:
      return r->GetDouble(m, f);
    default:
      return 0.0;
  }
}

bool within(double v, const v1::FieldRule& rule) {
  if (rule.finite() && !std::isfinite(v)) return false;
  if (rule.has_min() && !(rule.min_open() ? v > rule.min() : v >= rule.min())) return false;
  if (rule.has_max() && !(rule.max_open() ? v < rule.max() : v <= rule.max())) return false;
  return true;
}

// A bound as people write it: the shortest digits, and a power of ten from a million up as "1e9".
std::string bound_text(double v) {
  std::string text = fmt::format("{}", v);
  if (const auto e = text.find("e+"); e != std::string::npos) text.erase(e + 1, 1);
  const auto digits = text.find_first_not_of('-');
  if (text.size() - digits >= 7 && text.find_first_not_of('0', digits + 1) == std::string::npos &&
      text[digits] == '1') {
    text = text.substr(0, digits) + "1e" + std::to_string(text.size() - digits - 1);
  }
  return text;
}

template <class T>
bool parse_whole(std::string_view text, T& out) {
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, out);
  return ec == std::errc() && ptr == end && !text.empty();
}

// What a text for the field must look like, for errors.
const char* expected_form(const FieldDescriptor* f) {
  switch (f->cpp_type()) {
    case FieldDescriptor::CPPTYPE_INT32:
    case FieldDescriptor::CPPTYPE_INT64:
      return "an integer";
    case FieldDescriptor::CPPTYPE_UINT32:
    case FieldDescriptor::CPPTYPE_UINT64:
      return "a non-negative integer";
    case FieldDescriptor::CPPTYPE_FLOAT:
    case FieldDescriptor::CPPTYPE_DOUBLE:
      return "a number";
    case FieldDescriptor::CPPTYPE_BOOL:
      return "true or false";
    default:
      return "text";
  }
}

// Sets `f` of `m` from text, or returns false when the text is not of the field's form.
bool set_value(Message& m, const FieldDescriptor* f, std::string_view text) {
  const Reflection* r = m.GetReflection();
  switch (f->cpp_type()) {
    case FieldDescriptor::CPPTYPE_INT32: {
      std::int32_t v = 0;
      if (!parse_whole(text, v)) return false;
      r->SetInt32(&m, f, v);
      return true;
    }
    case FieldDescriptor::CPPTYPE_INT64: {
      std::int64_t v = 0;
      if (!parse_whole(text, v)) return false;
      r->SetInt64(&m, f, v);
      return true;
    }
    case FieldDescriptor::CPPTYPE_UINT32: {
      std::uint32_t v = 0;
      if (!parse_whole(text, v)) return false;
      r->SetUInt32(&m, f, v);
      return true;
    }
    case FieldDescriptor::CPPTYPE_UINT64: {
      std::uint64_t v = 0;
      if (!parse_whole(text, v)) return false;
      r->SetUInt64(&m, f, v);
      return true;
    }
    case FieldDescriptor::CPPTYPE_FLOAT: {
      float v = 0.0f;
      if (!parse_whole(text, v)) return false;
      r->SetFloat(&m, f, v);
      return true;
    }
    case FieldDescriptor::CPPTYPE_DOUBLE: {
      double v = 0.0;
      if (!parse_whole(text, v)) return false;
      r->SetDouble(&m, f, v);
      return true;
    }
    case FieldDescriptor::CPPTYPE_BOOL:
      if (text != "true" && text != "false") return false;
      r->SetBool(&m, f, text == "true");
      return true;
    case FieldDescriptor::CPPTYPE_STRING:
      r->SetString(&m, f, std::string(text));
      return true;
    default:
      return false;
  }
}

std::vector<SpecField> build_table() {
  std::vector<SpecField> fields;
  std::vector<const FieldDescriptor*> parents;
  collect(v1::JobSpec::descriptor(), "", parents, fields);
  // every default must be a valid value of its field: a table that says otherwise is a defect of this build
  v1::JobSpec scratch;
  for (const SpecField& f : fields) {
    if (f.rule->default_value().empty()) continue;
    if (!set_value(mutable_holder(scratch, f), f.field, f.rule->default_value())) {
      std::fprintf(stderr, "evo: the default \"%s\" of %s is not %s\n", f.rule->default_value().c_str(), f.path.c_str(),
                   expected_form(f.field));
      std::abort();
    }
  }
  return fields;
}

}  // namespace

const std::vector<SpecField>& spec_fields() {
  static const std::vector<SpecField> table = build_table();
  return table;
}

const SpecField* find_spec_field(std::string_view path) {
  for (const SpecField& f : spec_fields()) {
    if (f.path == path) return &f;
  }
  return nullptr;
}

bool is_set(const v1::JobSpec& spec, const SpecField& f) {
  const Message& m = holder(spec, f);
  if (f.field->has_presence()) return m.GetReflection()->HasField(m, f.field);
  if (f.field->cpp_type() == FieldDescriptor::CPPTYPE_STRING) return !m.GetReflection()->GetString(m, f.field).empty();
  return m.GetReflection()->HasField(m, f.field);  // a plain number: set when non-zero
}

std::string value_text(const v1::JobSpec& spec, const SpecField& f) {
  const Message& m = holder(spec, f);
  const Reflection* r = m.GetReflection();
  switch (f.field->cpp_type()) {
    case FieldDescriptor::CPPTYPE_INT32:
      return fmt::format("{}", r->GetInt32(m, f.field));
    case FieldDescriptor::CPPTYPE_INT64:
      return fmt::format("{}", r->GetInt64(m, f.field));
    case FieldDescriptor::CPPTYPE_UINT32:
      return fmt::format("{}", r->GetUInt32(m, f.field));
    case FieldDescriptor::CPPTYPE_UINT64:
      return fmt::format("{}", r->GetUInt64(m, f.field));
    case FieldDescriptor::CPPTYPE_FLOAT:
      return fmt::format("{}", r->GetFloat(m, f.field));
    case FieldDescriptor::CPPTYPE_DOUBLE:
      return fmt::format("{}", r->GetDouble(m, f.field));
    case FieldDescriptor::CPPTYPE_BOOL:
      return r->GetBool(m, f.field) ? "true" : "false";
    case FieldDescriptor::CPPTYPE_STRING:
      return quoted(r->GetString(m, f.field));
    default:
      return "?";
  }
}

Status set_from_text(v1::JobSpec& spec, const SpecField& f, std::string_view text, std::string_view source) {
  v1::JobSpec edited = spec;
  if (!set_value(mutable_holder(edited, f), f.field, text)) {
    return invalid_argument(fmt::format("{} = {} is not {}", source, quoted(text), expected_form(f.field)));
  }
  spec = std::move(edited);
  return Status::ok();
}

std::string limit_text(const v1::FieldRule& rule) {
  std::string text;
  if (rule.choices_size() > 0) {
    text = "one of ";
    for (int i = 0; i < rule.choices_size(); ++i) text += (i > 0 ? ", " : "") + rule.choices(i);
  } else if (rule.has_min() && rule.has_max()) {
    text = fmt::format("in {}{}, {}{}", rule.min_open() ? '(' : '[', bound_text(rule.min()), bound_text(rule.max()),
                       rule.max_open() ? ')' : ']');
  } else if (rule.has_min()) {
    text = fmt::format("{} {}", rule.min_open() ? ">" : ">=", bound_text(rule.min()));
  } else if (rule.has_max()) {
    text = fmt::format("{} {}", rule.max_open() ? "<" : "<=", bound_text(rule.max()));
  } else if (rule.has_max_bytes()) {
    text = fmt::format("at most {} bytes", rule.max_bytes());
  }
  if (rule.finite()) text = text.empty() ? "finite" : "finite and " + text;
  if (!text.empty() && !rule.unit().empty() && (rule.has_min() || rule.has_max())) text += " " + rule.unit();
  if (!text.empty() && !rule.note().empty()) text += " (" + rule.note() + ")";
  return text;
}

bool is_under_any(std::string_view path, const std::vector<std::string_view>& parts) {
  for (std::string_view part : parts) {
    if (path.substr(0, part.size()) == part && (path.size() == part.size() || path[part.size()] == '.')) return true;
  }
  return false;
}

void fill_spec_defaults(v1::JobSpec& spec, const std::vector<std::string_view>& skip) {
  for (const SpecField& f : spec_fields()) {
    if (f.rule->default_value().empty() || is_set(spec, f)) continue;
    if (is_under_any(f.path, skip)) continue;
    Message& m = mutable_holder(spec, f);
    if (const auto* oneof = f.field->real_containing_oneof(); oneof && m.GetReflection()->HasOneof(m, oneof)) continue;
    set_value(m, f.field, f.rule->default_value());  // build_table checked that every default parses
  }
}

Status check_spec_fields(const v1::JobSpec& spec) {
  for (const SpecField& f : spec_fields()) {
    if (!is_set(spec, f)) continue;
    const v1::FieldRule& rule = *f.rule;
    const Message& m = holder(spec, f);
    if (is_number(f.field)) {
      if (!within(number_of(m, f.field), rule)) {
        return invalid_argument(
            fmt::format("{} = {} is out of range: must be {}", f.path, value_text(spec, f), limit_text(rule)));
      }
      continue;
    }
    if (f.field->cpp_type() != FieldDescriptor::CPPTYPE_STRING) continue;
    const std::string& value = m.GetReflection()->GetString(m, f.field);
    if (rule.has_max_bytes() && value.size() > static_cast<std::size_t>(rule.max_bytes())) {
      return invalid_argument(
          fmt::format("{} has {} bytes: must be at most {}", f.path, value.size(), rule.max_bytes()));
    }
    if (rule.choices_size() > 0) {
      bool known = false;
      for (const std::string& c : rule.choices()) known = known || c == value;
      if (!known) {
        return invalid_argument(
            fmt::format("{} = {} is not known: must be {}", f.path, value_text(spec, f), limit_text(rule)));
      }
    }
  }
  return Status::ok();
}

}  // namespace evo
