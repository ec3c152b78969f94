/** @file minijson.cpp  @brief Recursive-descent JSON reader for tests. */
#include "minijson.h"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

const Json &Json::operator[](const std::string &k) const
{
    auto it = obj.find(k);
    if (it == obj.end()) throw std::runtime_error("missing key: " + k);
    return it->second;
}

namespace {
struct Parser {
    const std::string &s;
    size_t i = 0;
    explicit Parser(const std::string &t) : s(t) {}
    void ws() { while (i < s.size() && (s[i] == ' ' || s[i] == '\n' || s[i] == '\r' || s[i] == '\t')) i++; }
    [[noreturn]] void fail(const char *m) { throw std::runtime_error(std::string(m) + " at " + std::to_string(i)); }
    void expect(char c) { ws(); if (i >= s.size() || s[i] != c) fail("expected char"); i++; }
    std::string string_()
    {
        expect('"');
        std::string out;
        while (i < s.size() && s[i] != '"') {
            if (s[i] == '\\') {
                i++;
                if (i >= s.size()) fail("bad escape");
                const char e = s[i];
                out += (e == 'n') ? '\n' : (e == 't') ? '\t' : e;
                i++;
            } else {
                out += s[i++];
            }
        }
        if (i >= s.size()) fail("unterminated string");
        i++;
        return out;
    }
    Json value()
    {
        ws();
        if (i >= s.size()) fail("unexpected end");
        Json j;
        const char c = s[i];
        if (c == '{') {
            j.kind = Json::OBJ;
            i++;
            ws();
            if (s[i] == '}') { i++; return j; }
            for (;;) {
                std::string k = string_();
                expect(':');
                j.obj[k] = value();
                ws();
                if (s[i] == ',') { i++; continue; }
                expect('}');
                return j;
            }
        }
        if (c == '[') {
            j.kind = Json::ARR;
            i++;
            ws();
            if (s[i] == ']') { i++; return j; }
            for (;;) {
                j.arr.push_back(value());
                ws();
                if (s[i] == ',') { i++; continue; }
                expect(']');
                return j;
            }
        }
        if (c == '"') { j.kind = Json::STR; j.str = string_(); return j; }
        if (s.compare(i, 4, "true") == 0) { j.kind = Json::BOOL; j.b = true; i += 4; return j; }
        if (s.compare(i, 5, "false") == 0) { j.kind = Json::BOOL; i += 5; return j; }
        if (s.compare(i, 4, "null") == 0) { i += 4; return j; }
        if (s.compare(i, 3, "NaN") == 0) { j.kind = Json::NUM; j.num = std::nan(""); i += 3; return j; }
        char *end = 0;
        j.num = std::strtod(s.c_str() + i, &end);
        if (end == s.c_str() + i) fail("bad value");
        j.kind = Json::NUM;
        i = (size_t)(end - s.c_str());
        return j;
    }
};
}  // namespace

bool json_parse(const std::string &text, Json *out, std::string *err)
{
    try {
        Parser p(text);
        *out = p.value();
        return true;
    } catch (const std::exception &e) {
        if (err) *err = e.what();
        return false;
    }
}

bool json_load(const char *path, Json *out, std::string *err)
{
    std::ifstream f(path);
    if (!f) {
        if (err) *err = std::string("cannot open ") + path;
        return false;
    }
    std::stringstream ss;
    ss << f.rdbuf();
    return json_parse(ss.str(), out, err);
}
