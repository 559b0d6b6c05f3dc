/* area.h: what hardware each unit instantiates, and an area estimate in gate equivalents.
 *
 * Each unit lists its components (adders, multipliers, registers, ROM and RAM bits, dividers)
 * with their widths, derived from the design point and from which datapaths the stream needs
 * (presence.h); the area follows from these lists by the formulas below, so a reader can
 * count the hardware and check the estimate from the same description. A unit the stream does
 * not need is not instantiated: no components, no area, and a reason.
 *
 * Gate equivalents (GE, one 2-input NAND), typical of a standard-cell library:
 *   adder / subtractor, n bits        8 n       (carry-lookahead full adders)
 *   comparator, n bits                6 n
 *   register, n bits                  6 n       (D flip-flop with enable)
 *   2:1 multiplexer, n bits           2.5 n
 *   multiplier, a x b bits            7 a b     (array: AND plus full adder per partial product)
 *   restoring divider, a-bit quotient over b-bit operands: 8 b + 6 (a + b) (one subtractor, the
 *                                     quotient and remainder registers; one quotient bit per cycle)
 *   ROM, per bit                      0.3       (synthesised constant table)
 *   RAM, per bit                      1.5       (register-file table loaded per material)
 * The figures rank designs against each other; they are not a synthesis result.
 */
#ifndef SPANFX_AREA_H
#define SPANFX_AREA_H

#include <stdint.h>

#include "counters.h"
#include "design.h"
#include "presence.h"

/* GE per bit (per bit product for multipliers and array dividers, per bit and stage for shifters) */
#define SPANFX_GE_ADDER 8.0
#define SPANFX_GE_COMPARATOR 6.0
#define SPANFX_GE_REGISTER 6.0
#define SPANFX_GE_MUX 2.5
#define SPANFX_GE_MULTIPLIER 7.0
#define SPANFX_GE_ROM 0.3
#define SPANFX_GE_RAM 1.5
#define SPANFX_GE_SHIFTER 2.5
#define SPANFX_GE_ARRAY_DIVIDER 7.0

typedef enum spanfx_part_kind {
    SPANFX_PART_ADDER = 0,
    SPANFX_PART_COMPARATOR,
    SPANFX_PART_REGISTER,
    SPANFX_PART_MUX,
    SPANFX_PART_MULTIPLIER,
    SPANFX_PART_DIVIDER,
    SPANFX_PART_ROM,
    SPANFX_PART_RAM,
    SPANFX_PART_SHIFTER,          /* a bits shifted by a variable amount over b positions */
    SPANFX_PART_ARRAY_DIVIDER,    /* combinational: a quotient bits over a b-bit divisor */
    SPANFX_PART_KINDS
} spanfx_part_kind;

typedef struct spanfx_part {
    int unit;          /* spanfx_unit */
    int kind;          /* spanfx_part_kind */
    int count;
    int a, b;          /* widths: bits (a x b for multipliers, quotient a over operands b for
                        * dividers; bits in a for ROM and RAM) */
    const char *what;  /* its role, e.g. "gradient multiplier" */
} spanfx_part;


#define SPANFX_MAX_PARTS 96

/* Lists the parts of every present unit into parts (SPANFX_MAX_PARTS); returns their number. */
int spanfx_area_parts(const spanfx_design *d, const spanfx_presence *p, spanfx_part *parts);

/* GE of one part. */
double spanfx_part_ge(const spanfx_part *part);

/* Area by unit (SPANFX_UNIT_COUNT entries, GE) and in total. */
double spanfx_area(const spanfx_design *d, const spanfx_presence *p, double by_unit[SPANFX_UNIT_COUNT]);

/* Why unit u is left out for this stream and design, or NULL when it is present. */
const char *spanfx_unit_omitted(int unit, const spanfx_presence *p);

#endif
