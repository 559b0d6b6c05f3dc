/* cycles.c: the cycle model (documented in cycles.h). */
#include "cycles.h"

uint64_t spanfx_cycles_setup(const spanfx_design *d, const spanfx_recip_unit *r, int channels)
{
    uint64_t c = (uint64_t)d->setup_cycles + 2u * (uint64_t)(spanfx_coord_int_bits(d) + 2);
    if (channels > 0) c += (uint64_t)spanfx_recip_cycles(r) + 2u * (uint64_t)channels;
    return c;
}

void spanfx_cycles_begin(spanfx_cycle_acc *a, const spanfx_design *d)
{
    a->overlap = d->setup_overlap;
    a->total = 0;
    a->pending_raster = 0;
    a->have_pending = 0;
}

void spanfx_cycles_add(spanfx_cycle_acc *a, uint64_t setup, uint64_t raster)
{
    if (!a->overlap) {
        a->total += setup + raster;
        return;
    }
    if (a->have_pending)
        a->total += a->pending_raster > setup ? a->pending_raster : setup;
    else
        a->total += setup;
    a->pending_raster = raster;
    a->have_pending = 1;
}

uint64_t spanfx_cycles_end(spanfx_cycle_acc *a, uint64_t fill)
{
    if (a->overlap && a->have_pending) a->total += a->pending_raster;
    a->have_pending = 0;
    a->total += fill;
    return a->total;
}
