// How instructions name objects: the phrasings of each object category beyond its BBox name (the
// embedded world's catalog of household objects, common/world/object_catalog.cc) and a word
// matcher that finds a name or any of its phrasings in an instruction. Shared by the console's
// evidence (which highlights what the instruction names) and the house memory (which looks for
// remembered objects the instruction names). Lower case throughout.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace atena::world {

// Phrasings of `object_name` other than the name itself. `include_unseen`: also the phrasings that
// only the unseen-synonym shift uses (a person reading an instruction knows them; a navigator
// trained on the train split must not be handed them). Empty for a name outside the catalog.
const std::vector<std::string>& ObjectPhrasings(const std::string& object_name, bool include_unseen);

// Every category name of the catalog, sorted: the detector's label set, which the house memory
// recognises in instructions beside the names it has seen.
const std::vector<std::string>& CatalogObjectNames();

// One word of a text: its stem (lower case; a plural 's' dropped) and its byte span.
struct TextWord {
  std::string stem;
  size_t begin = 0, end = 0;
};
std::vector<TextWord> SplitWords(const std::string& text);
std::string StemWord(std::string w);

// Where a phrase occurs among `words`, word by word on stems: [first word index, last + 1).
struct PhraseMatch {
  size_t first = 0, last = 0;
};
std::vector<PhraseMatch> FindPhrase(const std::vector<TextWord>& words, const std::string& phrase);

}  // namespace atena::world
