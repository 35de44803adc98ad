// The paper preset's parameters and buffers equal the reference state_dict, name for name, shape for
// shape, in order; and `format_parameter_list` prints the same list as the reference TSV.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "endoddc/io/state_dict.h"
#include "endoddc/model/endoddc.h"
#include "support/shared_paths.h"

namespace endoddc::model {
namespace {

struct ReferenceRow {
  std::string name;
  std::string shape;  // "[d0, d1, ...]"
};

std::vector<ReferenceRow> read_reference() {
  std::ifstream in(test::shared_dir() + "/reference/endoddc_state_dict.tsv");
  EXPECT_TRUE(in.good()) << "cannot read the reference state_dict list";
  std::vector<ReferenceRow> rows;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    ReferenceRow row;
    std::getline(fields, row.name, '\t');
    std::getline(fields, row.shape, '\t');
    if (!row.name.empty()) rows.push_back(row);
  }
  return rows;
}

TEST(ReferenceNames, PaperPresetEqualsReferenceStateDict) {
  EndoDdc model(preset("paper"));
  const auto state = io::ordered_state_dict(*model);
  const auto reference = read_reference();
  ASSERT_EQ(reference.size(), 1176u);
  ASSERT_EQ(state.size(), reference.size());
  std::set<std::string> ours, theirs;
  for (std::size_t i = 0; i < state.size(); ++i) {
    ours.insert(state[i].first);
    theirs.insert(reference[i].name);
    EXPECT_EQ(state[i].first, reference[i].name) << "at row " << i;
  }
  for (const auto& name : theirs) EXPECT_TRUE(ours.count(name)) << "missing " << name;
  for (const auto& name : ours) EXPECT_TRUE(theirs.count(name)) << "unexpected " << name;
}

TEST(ReferenceNames, ParameterListPrintsTheReferenceRows) {
  EndoDdc model(preset("paper"));
  std::istringstream printed(io::format_parameter_list(io::ordered_state_dict(*model)));
  const auto reference = read_reference();
  std::string line;
  std::size_t i = 0;
  while (std::getline(printed, line)) {
    ASSERT_LT(i, reference.size());
    EXPECT_EQ(line, reference[i].name + "\t" + reference[i].shape);
    ++i;
  }
  EXPECT_EQ(i, reference.size());
}

TEST(ReferenceNames, PaperPresetHasTheReferenceParameterCount) {
  EndoDdc model(preset("paper"));
  int64_t count = 0;
  for (const auto& p : model->parameters()) count += p.numel();
  // NETWORK.md §13.1: 100,516,059 parameters including the 10 fixed DySPN offsets.
  EXPECT_EQ(count, 100516059);
}

}  // namespace
}  // namespace endoddc::model
