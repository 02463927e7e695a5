// The AndOrGraph written out: JSON for the plan and the tests, Graphviz for
// people (as the paper's Fig. 7).
#include "server/assembly/and_or_graph.h"

#include <cstdio>
#include <string>

namespace democap::assembly {
namespace {

void AppendJsonString(const std::string& s, std::string* out) {
  out->push_back('"');
  for (const char c : s) {
    switch (c) {
      case '"':
        *out += "\\\"";
        break;
      case '\\':
        *out += "\\\\";
        break;
      case '\n':
        *out += "\\n";
        break;
      case '\t':
        *out += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(c));
          *out += buf;
        } else {
          out->push_back(c);
        }
    }
  }
  out->push_back('"');
}

void AppendJsonStrings(const std::vector<std::string>& v, std::string* out) {
  out->push_back('[');
  for (size_t i = 0; i < v.size(); ++i) {
    if (i > 0) out->push_back(',');
    AppendJsonString(v[i], out);
  }
  out->push_back(']');
}

std::string DotEscape(const std::string& s) {
  std::string out;
  for (const char c : s) {
    if (c == '"' || c == '\\') out.push_back('\\');
    if (c == '\n') {
      out += "\\n";
      continue;
    }
    out.push_back(c);
  }
  return out;
}

}  // namespace

std::string AndOrGraph::ToJson() const {
  std::string out = "{\"parts\":";
  AppendJsonStrings(parts_, &out);
  out += ",\"mates\":[";
  for (size_t i = 0; i < mates_.size(); ++i) {
    if (i > 0) out += ',';
    out += "{\"name\":";
    AppendJsonString(mates_[i].name, &out);
    out += ",\"part_a\":";
    AppendJsonString(mates_[i].part_a, &out);
    out += ",\"part_b\":";
    AppendJsonString(mates_[i].part_b, &out);
    out += ",\"after\":";
    AppendJsonStrings(RequirementsOf(mates_[i].name), &out);
    out += '}';
  }
  out += "],\"nodes\":[";
  for (int i = 0; i < node_count(); ++i) {
    if (i > 0) out += ',';
    out += "{\"id\":" + std::to_string(i) + ",\"parts\":";
    AppendJsonStrings(nodes_[i].parts, &out);
    out += '}';
  }
  out += "],\"steps\":[";
  for (int i = 0; i < step_count(); ++i) {
    const Step& s = steps_[i];
    if (i > 0) out += ',';
    out += "{\"id\":" + std::to_string(i) + ",\"result\":" + std::to_string(s.result) +
           ",\"children\":[" + std::to_string(s.child_a) + "," + std::to_string(s.child_b) +
           "],\"mates\":";
    AppendJsonStrings(s.crossing_mates, &out);
    out += '}';
  }
  out += "]}";
  return out;
}

std::string AndOrGraph::ToDot() const {
  std::string out = "digraph and_or {\n  node [shape=box];\n  edge [arrowhead=none];\n";
  for (int i = 0; i < node_count(); ++i) {
    std::string label;
    for (const std::string& p : nodes_[i].parts) label += (label.empty() ? "" : "\n") + p;
    out += "  n" + std::to_string(i) + " [label=\"" + DotEscape(label) + "\"];\n";
  }
  for (int i = 0; i < step_count(); ++i) {
    const Step& s = steps_[i];
    const std::string id = "s" + std::to_string(i);
    std::string mates;
    for (const std::string& m : s.crossing_mates) mates += (mates.empty() ? "" : ", ") + m;
    out += "  " + id + " [shape=point, xlabel=\"" + DotEscape(mates) + "\"];\n";
    out += "  n" + std::to_string(s.result) + " -> " + id + ";\n";
    out += "  " + id + " -> n" + std::to_string(s.child_a) + ";\n";
    out += "  " + id + " -> n" + std::to_string(s.child_b) + ";\n";
  }
  out += "}\n";
  return out;
}

}  // namespace democap::assembly
