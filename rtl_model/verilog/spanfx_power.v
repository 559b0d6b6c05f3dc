// spanfx_power: the specular power unit, y = x^n (contract: rtl_model/power.h), by METHOD:
//   0 exact     square-and-multiply at 62 fraction bits (spanfx_power_chain), rounded to F bits
//   1 lut       y = T[round(x 2^K)] from a table of 2^K + 1 entries (i / 2^K)^n
//   2 lut_lerp  the same table, y = T[i] + floor((T[i+1] - T[i]) f / 2^(F-K)) for x = i 2^(F-K) + f
//   3 squaring  square-and-multiply at F bits, every product truncated (spanfx_power_chain)
//   4 schlick   y = round(x 2^F / (n (2^F - x) + x)), Schlick's x / (n - n x + x)
// x and y are uQ1.F (0 .. 2^F). The table methods hold BANKS tables (one per material: the
// table of its exponent), written through tbl_* before use; in_bank picks one per pixel. The
// chain methods take the exponent with each pixel (in_n, below 2^NB).
//
// Stream: a pixel per clock; latency NB + 1 (exact: the chain, then the rounding), NB
// (squaring), 1 (lut), 2 (lut_lerp: the index, then the interpolation), 2 (schlick: the divide,
// then its rounding step); the unit stalls while out_valid is high and out_ready low.
// Parameters (legal range): F 8..16, K 2..F-1, NB 1..12, BANKS 1..256.
module spanfx_power #(
    parameter METHOD = 2,
    parameter F = 12,
    parameter K = 8,
    parameter NB = 12,
    parameter BANKS = 1
) (
    input  wire          clk,
    input  wire          rst,
    input  wire          tbl_we,
    input  wire [7:0]    tbl_bank,
    input  wire [K:0]    tbl_addr,
    input  wire [F:0]    tbl_data,
    input  wire          in_valid,
    output wire          in_ready,
    input  wire [F:0]    in_x,
    input  wire [NB-1:0] in_n,
    input  wire [7:0]    in_bank,
    output wire          out_valid,
    input  wire          out_ready,
    output wire [F:0]    out_y
);
    localparam LAT = METHOD == 0 ? NB + 1 : METHOD == 3 ? NB : METHOD == 1 ? 1 : 2;
    localparam ENTRIES = (1 << K) + 1;
    reg [LAT-1:0] vq;
    wire en = ~vq[LAT-1] | out_ready;
    assign in_ready = en;
    assign out_valid = vq[LAT-1];
    always @(posedge clk)
        if (rst) vq <= {LAT{1'b0}};
        else if (en) vq <= LAT == 1 ? in_valid : {vq[LAT-2:0], in_valid};

    generate
        if (METHOD == 0 || METHOD == 3) begin : g_chain
            localparam G = METHOD == 0 ? 62 : F;
            wire [G:0] x = METHOD == 0 ? {{(G - F){1'b0}}, in_x} << (G - F) : in_x;
            wire [G:0] p;
            spanfx_power_chain #(.G(G), .NB(NB)) u_chain (.clk(clk), .en(en), .x(x), .n(in_n), .y(p));
            if (METHOD == 0) begin : g_round
                // to nearest at F bits (no tie occurs within the chain's accuracy)
                wire [G:0] rp = p + ({{G{1'b0}}, 1'b1} << (G - F - 1));
                reg  [F:0] y_q;
                always @(posedge clk) if (en) y_q <= rp[G:G-F];
                assign out_y = y_q;
            end else begin : g_trunc
                assign out_y = p;
            end
        end else if (METHOD == 1 || METHOD == 2) begin : g_table
            reg [F:0] ram [0:BANKS*ENTRIES-1];
            always @(posedge clk)
                if (tbl_we) ram[tbl_bank * ENTRIES + tbl_addr] <= tbl_data;
            if (METHOD == 1) begin : g_lut
                wire [F:0] idx = (in_x + ({{F{1'b0}}, 1'b1} << (F - K - 1))) >> (F - K);
                reg  [F:0] y_q;
                always @(posedge clk) if (en) y_q <= ram[in_bank * ENTRIES + idx];
                assign out_y = y_q;
            end else begin : g_lerp
                localparam SH = F - K;
                wire [F:0] i = in_x >> SH;
                wire       edge_ = SH == 0 || i >= (1 << K);
                wire [F:0] i1 = edge_ ? i : i + 1;
                reg  [F:0] a_q, b_q, f_q;
                reg        e_q;
                always @(posedge clk)
                    if (en) begin
                        a_q <= ram[in_bank * ENTRIES + i];
                        b_q <= ram[in_bank * ENTRIES + i1];
                        f_q <= in_x & ((1 << SH) - 1);
                        e_q <= edge_;
                    end
                // the table rises, so b >= a
                wire [2*F+1:0] d = (b_q - a_q) * f_q;
                reg  [F:0]     y_q;
                always @(posedge clk) if (en) y_q <= e_q ? a_q : a_q + (d >> SH);
                assign out_y = y_q;
            end
        end else begin : g_schlick
            localparam DW = F + NB + 2;
            wire [DW-1:0] one = {{(DW - 1){1'b0}}, 1'b1} << F;
            wire [DW-1:0] den = in_n * (one - in_x) + in_x;
            wire [DW+F:0] num = {{(DW - F){1'b0}}, in_x} << F;
            reg  [DW+F+1:0] q_n, q_d;
            reg             q_z;
            always @(posedge clk)
                if (en) begin
                    q_n <= 2 * num + den;
                    q_d <= 2 * den;
                    q_z <= den == 0;
                end
            wire [DW+F+1:0] quo = q_d == 0 ? 0 : q_n / q_d;
            reg  [F:0]      y_q;
            always @(posedge clk) if (en) y_q <= q_z ? one[F:0] : quo[F:0];
            assign out_y = y_q;
        end
    endgenerate
endmodule
