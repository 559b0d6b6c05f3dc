/* json.c: small JSON reader (contract in json.h). */
#include "json.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct parser {
    const char *s;
    size_t pos;
    char *err;
    size_t errlen;
    int failed;
    int depth;
} parser;

static void fail(parser *p, const char *what)
{
    if (!p->failed) snprintf(p->err, p->errlen, "manifest.json: byte %zu: %s", p->pos, what);
    p->failed = 1;
}

static void skip_ws(parser *p)
{
    while (p->s[p->pos] == ' ' || p->s[p->pos] == '\n' || p->s[p->pos] == '\r' || p->s[p->pos] == '\t') p->pos++;
}

static void value(parser *p, json *out);

static char *string(parser *p)
{
    size_t cap = 16, n = 0;
    char *buf = malloc(cap);
    if (!buf) { fail(p, "out of memory"); return NULL; }
    p->pos++; /* opening quote */
    for (;;) {
        char c = p->s[p->pos];
        if (c == '\0') { fail(p, "unterminated string"); free(buf); return NULL; }
        p->pos++;
        if (c == '"') break;
        if (c == '\\') {
            char e = p->s[p->pos];
            if (e == '\0') { fail(p, "unterminated string"); free(buf); return NULL; }
            p->pos++;
            switch (e) {
            case '"': case '\\': case '/': c = e; break;
            case 'n': c = '\n'; break;
            case 't': c = '\t'; break;
            case 'r': c = '\r'; break;
            case 'b': c = '\b'; break;
            case 'f': c = '\f'; break;
            case 'u': {
                unsigned v = 0;
                for (int k = 0; k < 4; k++) {
                    char h = p->s[p->pos];
                    if (h == '\0') { fail(p, "unterminated \\u escape"); free(buf); return NULL; }
                    p->pos++;
                    const int d = h >= '0' && h <= '9' ? h - '0' : h >= 'a' && h <= 'f' ? h - 'a' + 10
                                : h >= 'A' && h <= 'F' ? h - 'A' + 10 : -1;
                    if (d < 0) { fail(p, "bad hex digit in \\u escape"); free(buf); return NULL; }
                    v = v * 16u + (unsigned)d;
                }
                if (v > 127) { fail(p, "non-ASCII \\u escape"); free(buf); return NULL; }
                /* the strings become C strings: an embedded NUL would cut a key short and make
                 * "files\u0000x" the key "files" */
                if (v == 0) { fail(p, "\\u0000 (a NUL character) in a string"); free(buf); return NULL; }
                c = (char)v;
                break;
            }
            default: fail(p, "bad escape"); free(buf); return NULL;
            }
        }
        if (n + 2 > cap) {
            char *nb = realloc(buf, cap *= 2);
            if (!nb) { fail(p, "out of memory"); free(buf); return NULL; }
            buf = nb;
        }
        buf[n++] = c;
    }
    buf[n] = '\0';
    return buf;
}

static void push_item(parser *p, json *out, char *key)
{
    json *items = realloc(out->items, (out->n + 1) * sizeof *items);
    if (!items) { fail(p, "out of memory"); free(key); return; }
    out->items = items;
    memset(&out->items[out->n], 0, sizeof *out->items);
    if (out->type == JSON_OBJECT) {
        char **keys = realloc(out->keys, (out->n + 1) * sizeof *keys);
        if (!keys) { fail(p, "out of memory"); free(key); return; }
        out->keys = keys;
        out->keys[out->n] = key;
    }
    out->n++;
    value(p, &out->items[out->n - 1]);
}

static void value(parser *p, json *out)
{
    memset(out, 0, sizeof *out);
    if (++p->depth > 64) { fail(p, "nesting too deep"); return; }
    skip_ws(p);
    const char c = p->s[p->pos];
    if (c == '{' || c == '[') {
        out->type = c == '{' ? JSON_OBJECT : JSON_ARRAY;
        const char close = c == '{' ? '}' : ']';
        p->pos++;
        skip_ws(p);
        if (p->s[p->pos] == close) { p->pos++; p->depth--; return; }
        while (!p->failed) {
            char *key = NULL;
            skip_ws(p);
            if (out->type == JSON_OBJECT) {
                if (p->s[p->pos] != '"') { fail(p, "expected a key"); break; }
                key = string(p);
                if (!key) break;
                skip_ws(p);
                if (p->s[p->pos] != ':') { fail(p, "expected ':'"); free(key); break; }
                p->pos++;
            }
            push_item(p, out, key);
            skip_ws(p);
            if (p->s[p->pos] == ',') { p->pos++; continue; }
            if (p->s[p->pos] == close) { p->pos++; break; }
            fail(p, "expected ',' or a closing bracket");
        }
    } else if (c == '"') {
        out->type = JSON_STRING;
        out->string = string(p);
    } else if (strncmp(p->s + p->pos, "true", 4) == 0 || strncmp(p->s + p->pos, "false", 5) == 0) {
        out->type = JSON_BOOL;
        out->number = c == 't';
        p->pos += c == 't' ? 4 : 5;
    } else if (strncmp(p->s + p->pos, "null", 4) == 0) {
        out->type = JSON_NULL;
        p->pos += 4;
    } else if (c == '-' || (c >= '0' && c <= '9')) {
        /* JSON's number grammar, checked before strtod, which would also take 0x2, inf, nan and
         * leading zeros */
        const char *q = p->s + p->pos, *q0 = q;
        if (*q == '-') q++;
        if (*q == '0') q++;
        else if (*q >= '1' && *q <= '9') while (*q >= '0' && *q <= '9') q++;
        else { fail(p, "bad number"); p->depth--; return; }
        if (*q == '.') {
            q++;
            if (!(*q >= '0' && *q <= '9')) { fail(p, "bad number: a digit must follow the point"); p->depth--; return; }
            while (*q >= '0' && *q <= '9') q++;
        }
        if (*q == 'e' || *q == 'E') {
            q++;
            if (*q == '+' || *q == '-') q++;
            if (!(*q >= '0' && *q <= '9')) { fail(p, "bad number: a digit must follow the exponent"); p->depth--; return; }
            while (*q >= '0' && *q <= '9') q++;
        }
        if ((*q >= '0' && *q <= '9') || (*q >= 'a' && *q <= 'z') || (*q >= 'A' && *q <= 'Z') || *q == '.') {
            fail(p, "bad number (JSON numbers are decimal, without leading zeros)");
            p->depth--;
            return;
        }
        char num[64];
        const size_t len = (size_t)(q - q0);
        if (len >= sizeof num) { fail(p, "number too long"); p->depth--; return; }
        memcpy(num, q0, len);
        num[len] = '\0';
        out->type = JSON_NUMBER;
        out->number = strtod(num, NULL);
        p->pos += len;
    } else {
        fail(p, "unexpected character");
    }
    p->depth--;
}

json *json_parse(const char *text, char *err, size_t errlen)
{
    parser p = {text, 0, err, errlen, 0, 0};
    json *root = malloc(sizeof *root);
    if (!root) { snprintf(err, errlen, "manifest.json: out of memory"); return NULL; }
    value(&p, root);
    skip_ws(&p);
    if (!p.failed && p.s[p.pos] != '\0') fail(&p, "trailing characters");
    if (p.failed) { json_free(root); return NULL; }
    return root;
}

static void free_inner(json *j)
{
    for (size_t k = 0; k < j->n; k++) {
        free_inner(&j->items[k]);
        if (j->keys) free(j->keys[k]);
    }
    free(j->items);
    free(j->keys);
    free(j->string);
}

void json_free(json *j)
{
    if (!j) return;
    free_inner(j);
    free(j);
}

const json *json_get(const json *obj, const char *key)
{
    if (!obj || obj->type != JSON_OBJECT) return NULL;
    for (size_t k = 0; k < obj->n; k++)
        if (strcmp(obj->keys[k], key) == 0) return &obj->items[k];
    return NULL;
}
