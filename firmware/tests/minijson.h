/**
 * @file minijson.h
 * @brief Just enough JSON for the test data files (objects, arrays,
 *        strings without \u escapes, numbers, true/false/null).
 */
#ifndef RWP_MINIJSON_H
#define RWP_MINIJSON_H

#include <map>
#include <string>
#include <vector>

struct Json {
    enum Kind { NUL, BOOL, NUM, STR, ARR, OBJ } kind = NUL;
    bool b = false;
    double num = 0.0;
    std::string str;
    std::vector<Json> arr;
    std::map<std::string, Json> obj;

    const Json &operator[](const std::string &k) const;
    const Json &operator[](size_t i) const { return arr.at(i); }
    bool has(const std::string &k) const { return obj.count(k) != 0; }
    size_t size() const { return kind == ARR ? arr.size() : obj.size(); }
};

/** Parse text; on error returns false and sets `err`. */
bool json_parse(const std::string &text, Json *out, std::string *err);

/** Read and parse a file; false (with err) when missing or malformed. */
bool json_load(const char *path, Json *out, std::string *err);

#endif
