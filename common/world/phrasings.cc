#include "common/world/phrasings.h"

#include <algorithm>
#include <cctype>
#include <map>

#include "common/world/object_catalog.h"

namespace atena::world {

const std::vector<std::string>& ObjectPhrasings(const std::string& object_name, bool include_unseen) {
  using Table = std::map<std::string, std::vector<std::string>>;
  auto build = [](bool unseen) {
    Table t;
    for (const auto& c : ObjectCategories()) {
      auto& v = t[c.name];
      for (const auto& w : c.words.seen)
        if (w != c.name) v.push_back(w);
      if (unseen)
        for (const auto& w : c.words.unseen)
          if (w != c.name) v.push_back(w);
    }
    return t;
  };
  static const Table seen_only = build(false);
  static const Table all = build(true);
  static const std::vector<std::string> none;
  const Table& t = include_unseen ? all : seen_only;
  const auto it = t.find(object_name);
  return it == t.end() ? none : it->second;
}

const std::vector<std::string>& CatalogObjectNames() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> v;
    for (const auto& c : ObjectCategories()) v.push_back(c.name);
    std::sort(v.begin(), v.end());
    v.erase(std::unique(v.begin(), v.end()), v.end());
    return v;
  }();
  return names;
}

// Plural and singular name the same thing: "plants" matches "plant".
std::string StemWord(std::string w) {
  if (w.size() > 3 && w.back() == 's' && w[w.size() - 2] != 's') w.pop_back();
  return w;
}

std::vector<TextWord> SplitWords(const std::string& text) {
  std::vector<TextWord> words;
  size_t i = 0;
  auto in_word = [&](size_t k) {
    const unsigned char c = static_cast<unsigned char>(text[k]);
    return std::isalnum(c) || c == '\'' || c == '-';
  };
  while (i < text.size()) {
    while (i < text.size() && !in_word(i)) ++i;
    const size_t b = i;
    std::string w;
    while (i < text.size() && in_word(i))
      w += static_cast<char>(std::tolower(static_cast<unsigned char>(text[i++])));
    if (!w.empty()) words.push_back({StemWord(w), b, i});
  }
  return words;
}

std::vector<PhraseMatch> FindPhrase(const std::vector<TextWord>& words, const std::string& phrase) {
  std::vector<PhraseMatch> found;
  const std::vector<TextWord> pw = SplitWords(phrase);
  if (pw.empty() || pw.size() > words.size()) return found;
  for (size_t i = 0; i + pw.size() <= words.size(); ++i) {
    bool match = true;
    for (size_t j = 0; match && j < pw.size(); ++j) match = words[i + j].stem == pw[j].stem;
    if (match) found.push_back({i, i + pw.size()});
  }
  return found;
}

}  // namespace atena::world
