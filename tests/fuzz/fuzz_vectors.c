/* libFuzzer target over the readers of untrusted vector input: the manifest's JSON reader and
 * the $readmemh record unpacker under every layout. The first input byte picks the layout; the
 * rest is a manifest or a record line. Built and run by `make fuzz`. */
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "../../csrc/sim/json.h"
#include "../../csrc/vectors.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size == 0) return 0;
    char *text = malloc(size);
    if (!text) return 0;
    memcpy(text, data + 1, size - 1);
    text[size - 1] = '\0';
    char err[256];
    json *j = json_parse(text, err, sizeof err);
    if (j) {
        const json *files = json_get(j, "files");
        if (files && files->type == JSON_OBJECT)
            for (size_t k = 0; k < files->n; k++) (void)json_get(&files->items[k], "records");
        json_free(j);
    }
    spanfx_design d;
    spanfx_design_default(&d);
    spanfx_vlayout l;
    spanfx_vector_layout(&d, data[0] % SPANFX_VF_COUNT, &l);
    int64_t f[SPANFX_VF_MAX_FIELDS];
    char line[SPANFX_VF_MAX_DIGITS + 2];
    if (strlen(text) >= (size_t)l.hex_digits) {
        memcpy(line, text, (size_t)l.hex_digits);
        line[l.hex_digits] = '\0';
        if (spanfx_vector_unpack(&l, line, f) == 0) {
            char again[SPANFX_VF_MAX_DIGITS + 2];
            /* a record that unpacks must pack back to the same line (lowercase) */
            if (spanfx_vector_pack(&l, f, again) != 0) abort();
            for (int k = 0; k < l.hex_digits; k++)
                if (again[k] != (line[k] >= 'A' && line[k] <= 'F' ? line[k] - 'A' + 'a' : line[k])) abort();
        }
    }
    free(text);
    return 0;
}
