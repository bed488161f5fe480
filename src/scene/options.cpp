#include "scene/options.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <type_traits>

namespace penumbra {

namespace {

template <typename T>
constexpr OptionType type_of() {
    if constexpr (std::is_same_v<T, bool>)
        return OptionType::Boolean;
    else if constexpr (std::is_enum_v<T>)
        return OptionType::Choice;
    else if constexpr (std::is_same_v<T, uint64_t>)
        return OptionType::Unsigned;
    else if constexpr (std::is_integral_v<T>)
        return OptionType::Integer;
    else
        return OptionType::Number;
}

template <typename T>
std::vector<std::string_view> choices_of() {
    std::vector<std::string_view> names;
    if constexpr (std::is_enum_v<T>)
        for (const auto& [name, value] : EnumNames<T>::values) names.push_back(name);
    return names;
}

// Stores a value already checked by check_option.
template <typename T>
void store(T& member, const OptionValue& v) {
    if constexpr (std::is_same_v<T, bool>) {
        member = std::get<bool>(v);
    } else if constexpr (std::is_enum_v<T>) {
        for (const auto& [name, value] : EnumNames<T>::values)
            if (name == std::get<std::string>(v)) member = value;
    } else if constexpr (std::is_same_v<T, uint64_t>) {
        member = std::get<uint64_t>(v);
    } else if constexpr (std::is_integral_v<T>) {
        member = static_cast<T>(std::get<int64_t>(v));
    } else {
        member = std::get<double>(v);
    }
}

template <typename T>
OptionValue load(const T& member) {
    if constexpr (std::is_same_v<T, bool>) {
        return member;
    } else if constexpr (std::is_enum_v<T>) {
        for (const auto& [name, value] : EnumNames<T>::values)
            if (value == member) return std::string(name);
        return std::string();
    } else if constexpr (std::is_same_v<T, uint64_t>) {
        return member;
    } else if constexpr (std::is_integral_v<T>) {
        return int64_t(member);
    } else {
        return double(member);
    }
}

std::string number_text(double x) {
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%.10g", x);
    return buf;
}

std::string join(const std::vector<std::string_view>& names) {
    std::string out;
    for (std::string_view n : names) out += (out.empty() ? "" : ", ") + std::string(n);
    return out;
}

// The largest value an integer option's member can hold.
template <typename T>
constexpr double type_max() {
    if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>)
        return double(std::numeric_limits<T>::max());
    else
        return std::numeric_limits<double>::infinity();
}

}  // namespace

const std::vector<OptionInfo>& render_options() {
    static const std::vector<OptionInfo> table = [] {
        std::vector<OptionInfo> t;
#define PENUMBRA_OPTION_INFO(name, type, init, flag, range, help)                             \
    t.push_back(OptionInfo{#name, flag, help, type_of<type>(), range, type_max<type>(),       \
                           choices_of<type>(),                                                \
                           [](RenderSettings& s, const OptionValue& v) { store(s.name, v); }, \
                           [](const RenderSettings& s) { return load(s.name); }});
        PENUMBRA_RENDER_OPTIONS(PENUMBRA_OPTION_INFO)
#undef PENUMBRA_OPTION_INFO
        return t;
    }();
    return table;
}

std::string option_expectation(const OptionInfo& o) {
    const OptionRange& r = o.range;
    bool bounded_above = std::isfinite(r.hi);
    switch (o.type) {
        case OptionType::Boolean:
            return "true or false";
        case OptionType::Choice:
            return "one of: " + join(o.choices);
        case OptionType::Unsigned:
            return "a non-negative integer";
        case OptionType::Integer:
            if (bounded_above && std::isfinite(r.lo))
                return "an integer in [" + number_text(r.lo) + ", " + number_text(r.hi) + "]";
            return std::isfinite(r.lo) ? "an integer >= " + number_text(r.lo) : "an integer";
        case OptionType::Number:
            if (r.open_below && r.lo == 0 && !bounded_above) return "a positive number";
            if (std::isfinite(r.lo))
                return "a number " + std::string(r.open_below ? "> " : ">= ") + number_text(r.lo) +
                       (bounded_above ? " and <= " + number_text(r.hi) : "");
            return "a number";
    }
    return "a value";
}

std::string check_option(const OptionInfo& o, const OptionValue& v) {
    auto expected = [&](const std::string& found) {
        return "expected " + option_expectation(o) + ", found " + found;
    };
    switch (o.type) {
        case OptionType::Boolean:
            return std::holds_alternative<bool>(v) ? "" : expected("another type");
        case OptionType::Choice: {
            const std::string* name = std::get_if<std::string>(&v);
            if (!name) return expected("another type");
            for (std::string_view c : o.choices)
                if (c == *name) return "";
            return "unknown " + std::string(o.key) + " '" + *name +
                   "'; expected one of: " + join(o.choices);
        }
        case OptionType::Unsigned:
            return std::holds_alternative<uint64_t>(v) ? "" : expected("another type");
        case OptionType::Integer: {
            const int64_t* n = std::get_if<int64_t>(&v);
            if (!n) return expected("another type");
            if (double(*n) < o.range.lo || double(*n) > o.range.hi || double(*n) > o.storage_max)
                return expected(std::to_string(*n));
            return "";
        }
        case OptionType::Number: {
            const double* x = std::get_if<double>(&v);
            if (!x) return expected("another type");
            bool below = o.range.open_below ? !(*x > o.range.lo) : !(*x >= o.range.lo);
            if (below || !(*x <= o.range.hi)) return expected(number_text(*x));
            return "";
        }
    }
    return "";
}

bool parse_option_text(const OptionInfo& o, const std::string& text, OptionValue& value,
                       std::string& error) {
    auto fail = [&] {
        error = "expected " + option_expectation(o) + ", found '" + text + "'";
        return false;
    };
    const char* begin = text.c_str();
    char* end = nullptr;
    errno = 0;
    switch (o.type) {
        case OptionType::Boolean:
            if (text == "true" || text == "false") {
                value = text == "true";
                break;
            }
            return fail();
        case OptionType::Choice:
            value = text;
            break;
        case OptionType::Unsigned: {
            if (text.empty() || text[0] == '-' || text[0] == '+') return fail();
            unsigned long long n = std::strtoull(begin, &end, 10);
            if (end == begin || *end != '\0' || errno == ERANGE) return fail();
            value = uint64_t(n);
            break;
        }
        case OptionType::Integer: {
            long long n = std::strtoll(begin, &end, 10);
            if (end == begin || *end != '\0' || errno == ERANGE) return fail();
            value = int64_t(n);
            break;
        }
        case OptionType::Number: {
            double x = std::strtod(begin, &end);
            if (end == begin || *end != '\0' || !std::isfinite(x)) return fail();
            value = x;
            break;
        }
    }
    std::string e = check_option(o, value);
    if (e.empty()) return true;
    if (o.type == OptionType::Choice) {
        error = e;
        return false;
    }
    return fail();
}

std::string option_text(const OptionValue& v) {
    if (const bool* b = std::get_if<bool>(&v)) return *b ? "true" : "false";
    if (const int64_t* n = std::get_if<int64_t>(&v)) return std::to_string(*n);
    if (const uint64_t* u = std::get_if<uint64_t>(&v)) return std::to_string(*u);
    if (const double* x = std::get_if<double>(&v)) return number_text(*x);
    return std::get<std::string>(v);
}

std::string options_markdown() {
    std::string out =
        "| scene key (`render`) | flag | accepts | default | meaning |\n"
        "|---|---|---|---|---|\n";
    RenderSettings defaults;
    for (const OptionInfo& o : render_options()) {
        std::string accepts;
        if (o.type == OptionType::Choice) {
            for (std::string_view c : o.choices) {
                accepts.append(accepts.empty() ? "`" : ", `").append(c).append("`");
            }
        } else {
            accepts = option_expectation(o);
        }
        OptionValue d = o.get(defaults);
        // A default outside the range means "chosen by the method"; the help says how.
        std::string shown = "see meaning";
        if (check_option(o, d).empty()) shown = std::string("`").append(option_text(d)).append("`");
        out.append("| `").append(o.key).append("` | `").append(o.flag).append("` | ");
        out.append(accepts).append(" | ").append(shown).append(" | ").append(o.help).append(" |\n");
    }
    return out;
}

}  // namespace penumbra
