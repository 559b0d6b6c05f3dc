/* json.h: a small JSON reader for spanfx-sim's manifest: objects, arrays, strings (with the
 * standard escapes; \u escapes of ASCII only), numbers, true, false, null. The parsed tree is
 * owned by the caller (json_free). Errors name the byte offset. */
#ifndef SPANFX_SIM_JSON_H
#define SPANFX_SIM_JSON_H

#include <stddef.h>

typedef enum json_type { JSON_NULL, JSON_BOOL, JSON_NUMBER, JSON_STRING, JSON_ARRAY, JSON_OBJECT } json_type;

typedef struct json {
    json_type type;
    double number;          /* JSON_NUMBER, JSON_BOOL (0 or 1) */
    char *string;           /* JSON_STRING */
    size_t n;               /* JSON_ARRAY, JSON_OBJECT: number of items */
    struct json *items;     /* the items */
    char **keys;            /* JSON_OBJECT: the keys, in file order */
} json;

/* Parses text; returns the root (malloc'd) or NULL with a message in err. */
json *json_parse(const char *text, char *err, size_t errlen);
void json_free(json *j);

/* Member of an object, or NULL. */
const json *json_get(const json *obj, const char *key);

#endif
