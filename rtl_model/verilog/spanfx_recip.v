// spanfx_recip: the reciprocal unit of setup (contract: rtl_model/recip.h), 1 / a for an integer
// 1 <= a < 2^62: with n = bitlen(a), the mantissa Y ~ 2^(RF + n - 1) / a in [2^(RF-1), 2^RF]
// (uQ1.RF) and shift = RF + n - 1, so that 1/a ~ Y 2^-shift. By METHOD:
//   0 exact  a restoring divider, one quotient bit per clock: RF + 1 bits and a guard bit of
//            2^(n-1) / a, then rounded to nearest, ties to even, with the sticky remainder
//   1 nr     a seed from a ROM of 2^KS entries (round(2^RF / midpoint) of each interval of m, the
//            KS bits after a's leading one), then ITER Newton-Raphson steps y <- y (2 - m y) on
//            one multiplier, m truncated to RF + 1 fraction bits and every product truncated;
//            the result clamped to [2^(RF-1), 2^RF]
//
// Stream: one division at a time (in_ready while idle); latency RF + 2 clocks (exact: a quotient
// bit as the division is taken, then one per clock, the rounding with the last), 1 + 2 ITER (nr:
// the ROM, then two multiplies per step); the result is held until out_ready, and the next
// division is taken as it leaves.
// Parameters (legal range): RF 8..28, KS 2..10, ITER 0..4, AW 2..62.
module spanfx_recip #(
    parameter METHOD = 0,
    parameter RF = 24,
    parameter KS = 6,
    parameter ITER = 2,
    parameter AW = 62                  // width of a: the doubled area's (2 wc + 2 bits on the chip)
) (
    input  wire         clk,
    input  wire         rst,
    input  wire         in_valid,
    output wire         in_ready,
    input  wire [AW-1:0] in_a,
    output reg          out_valid,
    input  wire         out_ready,
    output reg  [RF:0]  out_mant,
    output reg  [7:0]   out_shift
);
    localparam G = RF + 1;
    function [6:0] bitlen;
        input [AW-1:0] x;
        integer b;
        begin
            bitlen = 0;
            for (b = 0; b < AW; b = b + 1) if (x[b]) bitlen = b + 1;
        end
    endfunction

    reg        busy;
    reg [6:0]  count;
    reg [AW-1:0] a;
    reg [6:0]  n;
    assign in_ready = ~busy & (~out_valid | out_ready);
    wire take = in_valid & in_ready;
    wire [6:0] n_in = bitlen(in_a);
    wire [AW:0] one = 1;

    generate
        if (METHOD == 0) begin : g_exact
            reg [AW:0]   rem;
            reg [RF+1:0] q;
            wire [AW:0]  rs = rem >= {1'b0, a} ? rem - {1'b0, a} : rem;
            wire [RF+1:0] qn = {q[RF:0], rem >= {1'b0, a}};
            // the rounding of the last step's quotient: guard bit, sticky remainder, parity
            wire          guard = qn[0];
            wire [RF:0]   qh = qn[RF+1:1];
            wire          sticky = (rs << 1) != 0;
            wire [RF:0]   qr = guard && (sticky || qh[0]) ? qh + 1'b1 : qh;
            always @(posedge clk) begin
                if (rst) begin
                    busy <= 1'b0;
                    out_valid <= 1'b0;
                end else begin
                    if (out_valid && out_ready) out_valid <= 1'b0;
                    if (take) begin
                        // the first quotient bit as the division is taken: 2^(n-1) >= a only
                        // for a power of two
                        busy <= 1'b1;
                        a <= in_a;
                        n <= n_in;
                        rem <= ((one << (n_in - 1)) >= {1'b0, in_a} ? (one << (n_in - 1)) - {1'b0, in_a}
                                                                     : (one << (n_in - 1))) << 1;
                        q <= {{(RF + 1){1'b0}}, (one << (n_in - 1)) >= {1'b0, in_a}};
                        count <= 1;
                    end else if (busy) begin
                        rem <= rs << 1;
                        q <= qn;
                        count <= count + 1'b1;
                        if (count == RF + 1) begin
                            busy <= 1'b0;
                            out_valid <= 1'b1;
                            out_mant <= qr;
                            out_shift <= RF + n - 1;
                        end
                    end
                end
            end
        end else begin : g_nr
            reg [RF:0] rom [0:(1<<KS)-1];
            integer i;
            initial
                for (i = 0; i < (1 << KS); i = i + 1)
                    rom[i] = (2 * (64'd1 << (RF + KS + 1)) + (64'd1 << (KS + 1)) + 2 * i + 1) /
                             (2 * ((64'd1 << (KS + 1)) + 2 * i + 1));
            localparam YW = RF + 4;
            reg [G:0]      m;
            reg [YW-1:0]   y;
            reg [G+YW:0]   p;
            reg            phase;     // 0: p = m y, 1: y = y (2 - p)
            wire [AW-1+G:0] aw = {{G{1'b0}}, in_a};
            wire [AW-1+G:0] ms = n_in - 1 <= G ? aw << (G - (n_in - 1)) : aw >> ((n_in - 1) - G);
            wire [G:0]     mw = ms[G:0];
            wire [KS-1:0]  idx = mw >> (G - KS);
            wire [G+YW:0]  two = {{(YW - 1){1'b0}}, 1'b1, {(G + 1){1'b0}}};
            wire [G+YW:0]  t = p >= two ? {(G + YW + 1){1'b0}} : two - p;
            wire [2*(G+YW)+1:0] prod = phase ? y * t : m * y;
            wire [YW-1:0]  lo = {{(YW - RF){1'b0}}, 1'b1, {(RF - 1){1'b0}}}, hi = {{(YW - RF - 1){1'b0}}, 1'b1, {RF{1'b0}}};
            wire [2*(G+YW)+1:0] yn = prod >> G;
            wire [YW-1:0]  seed = {{(YW - RF - 1){1'b0}}, rom[idx]};
            always @(posedge clk) begin
                if (rst) begin
                    busy <= 1'b0;
                    out_valid <= 1'b0;
                end else begin
                    if (out_valid && out_ready) out_valid <= 1'b0;
                    if (take) begin
                        busy <= 1'b1;
                        n <= n_in;
                        m <= mw;
                        y <= seed;
                        phase <= 1'b0;
                        count <= 0;
                        if (ITER == 0) begin
                            busy <= 1'b0;
                            out_valid <= 1'b1;
                            out_mant <= seed < lo ? lo[RF:0] : seed > hi ? hi[RF:0] : seed[RF:0];
                            out_shift <= RF + n_in - 1;
                        end
                    end else if (busy) begin
                        if (!phase) p <= prod >> RF;
                        else y <= yn[YW-1:0];
                        phase <= ~phase;
                        if (phase) count <= count + 1'b1;
                        if (phase && count == ITER - 1) begin
                            busy <= 1'b0;
                            out_valid <= 1'b1;
                            out_mant <= yn < lo ? lo[RF:0] : yn > hi ? hi[RF:0] : yn[RF:0];
                            out_shift <= RF + n - 1;
                        end
                    end
                end
            end
        end
    endgenerate
endmodule
