// The options table is the one declaration of every render option: the scene parser, the
// flags and docs/options.md all come from it.
#include "scene/options.h"

#include <gtest/gtest.h>

#include <fstream>
#include <set>
#include <sstream>

namespace penumbra {
namespace {

const OptionInfo& option(std::string_view key) {
    for (const OptionInfo& o : render_options())
        if (o.key == key) return o;
    ADD_FAILURE() << "no option " << key;
    return render_options().front();
}

TEST(Options, DocsTableIsTheOneTheTableMakes) {
    std::ifstream in(std::string(PENUMBRA_SOURCE_DIR) + "/docs/options.md");
    ASSERT_TRUE(in) << "docs/options.md is missing";
    std::stringstream text;
    text << in.rdbuf();
    EXPECT_NE(text.str().find(options_markdown()), std::string::npos)
        << "docs/options.md is out of date; regenerate its table with "
           "`penumbra options --markdown`";
}

TEST(Options, KeysAndFlagsAreUniqueAndFlagsFollowTheKeys) {
    std::set<std::string_view> keys, flags;
    for (const OptionInfo& o : render_options()) {
        EXPECT_TRUE(keys.insert(o.key).second) << o.key;
        EXPECT_TRUE(flags.insert(o.flag).second) << o.flag;
        EXPECT_TRUE(o.flag.starts_with("--")) << o.flag;
        EXPECT_FALSE(o.help.empty()) << o.key;
    }
    EXPECT_EQ(option("confusion").flag, "--no-confusion");
    EXPECT_EQ(option("map_memory_mb").flag, "--map-memory");
}

TEST(Options, SetAndGetReachTheSettingsMembers) {
    RenderSettings s;
    option("light_rays").set(s, int64_t(4096));
    option("shadow_form").set(s, std::string("negative"));
    option("confusion").set(s, false);
    option("refine_texels").set(s, 0.25);
    option("seed").set(s, uint64_t(1) << 60);
    EXPECT_EQ(s.light_rays, 4096);
    EXPECT_EQ(s.shadow_form, ShadowForm::Negative);
    EXPECT_FALSE(s.confusion);
    EXPECT_DOUBLE_EQ(s.refine_texels, 0.25);
    EXPECT_EQ(s.seed, uint64_t(1) << 60);
    EXPECT_EQ(std::get<int64_t>(option("bounces").get(RenderSettings{})), 31);
}

TEST(Options, ChecksSayWhatIsExpected) {
    EXPECT_EQ(check_option(option("spp"), int64_t(0)), "expected an integer >= 1, found 0");
    EXPECT_EQ(check_option(option("spp"), int64_t(1)), "");
    EXPECT_EQ(check_option(option("refine_texels"), 0.0), "expected a positive number, found 0");
    EXPECT_EQ(check_option(option("time_limit"), -1.0), "expected a number >= 0, found -1");
    EXPECT_EQ(check_option(option("method"), std::string("photon")),
              "unknown method 'photon'; expected one of: path, twopass, bdpt");
    // An int member cannot hold more than 2^31 - 1.
    EXPECT_NE(check_option(option("spp"), int64_t(1) << 40), "");
    EXPECT_EQ(check_option(option("light_rays"), int64_t(1) << 40), "");
    // Options that size threads or recursion are bounded: beyond these, renders crashed.
    EXPECT_EQ(check_option(option("threads"), int64_t(100000)),
              "expected an integer in [0, 1024], found 100000");
    EXPECT_EQ(check_option(option("max_depth"), int64_t(1000000000)),
              "expected an integer in [1, 1024], found 1000000000");
    EXPECT_EQ(check_option(option("bounces"), int64_t(1000000000)),
              "expected an integer in [0, 100], found 1000000000");
    EXPECT_EQ(check_option(option("max_refine"), int64_t(40)),
              "expected an integer in [0, 8], found 40");
    EXPECT_EQ(check_option(option("max_depth"), int64_t(1024)), "");
}

TEST(Options, FlagTextIsReadAsTheOptionsType) {
    OptionValue v;
    std::string error;
    EXPECT_TRUE(parse_option_text(option("spp"), "16", v, error));
    EXPECT_EQ(std::get<int64_t>(v), 16);
    EXPECT_FALSE(parse_option_text(option("spp"), "1.5", v, error));
    EXPECT_EQ(error, "expected an integer >= 1, found '1.5'");
    EXPECT_FALSE(parse_option_text(option("spp"), "-1", v, error));
    EXPECT_EQ(error, "expected an integer >= 1, found '-1'");
    EXPECT_FALSE(parse_option_text(option("seed"), "-3", v, error));
    EXPECT_TRUE(parse_option_text(option("seed"), "1152921504606846977", v, error));
    EXPECT_EQ(std::get<uint64_t>(v), 1152921504606846977ull);
    EXPECT_FALSE(parse_option_text(option("kernel"), "square", v, error));
    EXPECT_EQ(error, "unknown kernel 'square'; expected one of: elliptical, circular");
    EXPECT_FALSE(parse_option_text(option("map_density"), "nan", v, error));
}

}  // namespace
}  // namespace penumbra
