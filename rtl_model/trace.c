/* trace.c: unit-boundary records (contract in trace.h). */
#include "trace.h"

#include <stdlib.h>
#include <string.h>

static const int nfields[SPANFX_TR_KINDS] = {8, 12, 10, 4, 5, 4, 6, 5, 5, 6, 6, 4, 4, 8, 5, 7, 8, 7, 6, 6, 6, 3, 7};

int spanfx_trace_fields(int kind)
{
    return kind >= 0 && kind < SPANFX_TR_KINDS ? nfields[kind] : 0;
}

void spanfx_trace_init(spanfx_trace *t)
{
    memset(t, 0, sizeof *t);
}

void spanfx_trace_free(spanfx_trace *t)
{
    for (int k = 0; k < SPANFX_TR_KINDS; k++) free(t->list[k].v);
    memset(t, 0, sizeof *t);
}

int64_t *spanfx_trace_reserve(spanfx_trace *t, int kind, size_t n)
{
    spanfx_trace_list *l = &t->list[kind];
    const size_t nf = (size_t)nfields[kind];
    if (t->failed) return NULL;
    if (l->n + n > l->cap) {
        size_t cap = l->cap ? l->cap : 1024;
        while (cap < l->n + n) cap *= 2;
        int64_t *v = realloc(l->v, cap * nf * sizeof *v);
        if (!v) {
            t->failed = 1;
            return NULL;
        }
        l->v = v;
        l->cap = cap;
    }
    int64_t *base = l->v + l->n * nf;
    l->n += n;
    return base;
}

void spanfx_trace_emit(spanfx_trace *t, int kind, const int64_t *fields)
{
    int64_t *r = spanfx_trace_reserve(t, kind, 1);
    if (r) memcpy(r, fields, (size_t)nfields[kind] * sizeof *fields);
}
