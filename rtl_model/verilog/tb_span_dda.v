// tb_span_dda: replays a span DDA golden vector set (span_dda_in.hex, span_dda.hex) through
// span_dda.v and checks every pixel bit for bit. Not synthesizable.
//
// Usage (tests/test_verilog.py derives every parameter from the set's manifest.json):
//   iverilog -g2005 -o tb -P tb_span_dda.WMAX=.. -P tb_span_dda.IN_BITS=.. ... tb_span_dda.v span_dda.v
//   vvp -n tb +in=span_dda_in.hex +out=span_dda.hex
// Prints "PASS <n> pixels", or one "FAIL ..." line for the first problem and ends with $fatal.
//
// The records are read as the manifest lays them out: fields most significant first in the order
//   in:  prim row x0 count ch w start step      out: prim row x ch value
// so bit offsets are computed from the least significant end, where the field order fixes them
// whatever the top padding is.
module tb_span_dda;

    parameter WMAX       = 40;    // width of start, step and value: the widest register
    parameter IN_BITS    = 168;   // span_dda_in.hex: 4 * hex_digits
    parameter OUT_BITS   = 104;   // span_dda.hex: 4 * hex_digits
    parameter N_IN       = 1;     // records in span_dda_in.hex
    parameter N_OUT      = 1;     // records in span_dda.hex
    parameter PRIM_BITS  = 24;
    parameter ROW_BITS   = 16;
    parameter X_BITS     = 16;    // x0 in and x out
    parameter COUNT_BITS = 16;
    parameter CH_BITS    = 8;
    parameter WF_BITS    = 8;     // the w field

    localparam IN_STEP  = 0;
    localparam IN_START = IN_STEP + WMAX;
    localparam IN_W     = IN_START + WMAX;
    localparam IN_CH    = IN_W + WF_BITS;
    localparam IN_COUNT = IN_CH + CH_BITS;
    localparam IN_X0    = IN_COUNT + COUNT_BITS;
    localparam IN_ROW   = IN_X0 + X_BITS;
    localparam IN_PRIM  = IN_ROW + ROW_BITS;
    localparam IN_REC   = IN_PRIM + PRIM_BITS;

    localparam OUT_VALUE = 0;
    localparam OUT_CH    = OUT_VALUE + WMAX;
    localparam OUT_X     = OUT_CH + CH_BITS;
    localparam OUT_ROW   = OUT_X + X_BITS;
    localparam OUT_PRIM  = OUT_ROW + ROW_BITS;
    localparam OUT_REC   = OUT_PRIM + PRIM_BITS;

    reg [IN_BITS-1:0]  mem_in  [0:N_IN-1];
    reg [OUT_BITS-1:0] mem_out [0:N_OUT-1];

    reg [8*4096-1:0] in_name, out_name;

    reg             clk, rst, load, step;
    reg  [WMAX-1:0] start, step_value;
    wire [WMAX-1:0] value;

    span_dda #(.W(WMAX)) dut (
        .clk(clk), .rst(rst), .load(load), .step(step),
        .start(start), .step_value(step_value), .value(value)
    );

    initial clk = 1'b0;
    always #5 clk = ~clk;

    // Decoded input record.
    reg [PRIM_BITS-1:0]  i_prim;
    reg [ROW_BITS-1:0]   i_row;
    reg [X_BITS-1:0]     i_x0;
    reg [COUNT_BITS-1:0] i_count;
    reg [CH_BITS-1:0]    i_ch;
    reg [WF_BITS-1:0]    i_w;
    reg [WMAX-1:0]       i_start, i_step;
    // Decoded output record and what the input record predicts for it.
    reg [PRIM_BITS-1:0]  o_prim;
    reg [ROW_BITS-1:0]   o_row;
    reg [X_BITS-1:0]     o_x, x_exp;
    reg [CH_BITS-1:0]    o_ch;
    reg [WMAX-1:0]       o_value;
    reg [WMAX-1:0]       mask;

    reg [IN_BITS-1:0]  rec_in;
    reg [OUT_BITS-1:0] rec_out;

    integer i, k, o;
    reg [63:0] total;

    // Low w bits of v, sign-extended to WMAX bits (the format's rule for start, step and value).
    function [WMAX-1:0] sext;
        input [WMAX-1:0] v;
        input [WMAX-1:0] m;
        begin
            sext = (v & m) | ((v & ~(m >> 1) & m) != 0 ? ~m : {WMAX{1'b0}});
        end
    endfunction

    task decode_in;
        input integer idx;
        begin
            rec_in  = mem_in[idx];
            i_prim  = rec_in[IN_PRIM  +: PRIM_BITS];
            i_row   = rec_in[IN_ROW   +: ROW_BITS];
            i_x0    = rec_in[IN_X0    +: X_BITS];
            i_count = rec_in[IN_COUNT +: COUNT_BITS];
            i_ch    = rec_in[IN_CH    +: CH_BITS];
            i_w     = rec_in[IN_W     +: WF_BITS];
            i_start = rec_in[IN_START +: WMAX];
            i_step  = rec_in[IN_STEP  +: WMAX];
            // w bits set: a shift by WMAX or more gives all ones, as wanted for w = WMAX.
            mask    = ~({WMAX{1'b1}} << i_w);
        end
    endtask

    task decode_out;
        input integer idx;
        begin
            rec_out = mem_out[idx];
            o_prim  = rec_out[OUT_PRIM  +: PRIM_BITS];
            o_row   = rec_out[OUT_ROW   +: ROW_BITS];
            o_x     = rec_out[OUT_X     +: X_BITS];
            o_ch    = rec_out[OUT_CH    +: CH_BITS];
            o_value = rec_out[OUT_VALUE +: WMAX];
        end
    endtask

    // Every FAIL line about a pixel starts the same way so that a script can find the record;
    // prim/row/x/ch are the ones the input record predicts.
    task fail_field;
        input [8*8-1:0] name;
        input [63:0] expected;
        input [63:0] got;
        begin
            $display("FAIL record %0d prim %0d row %0d x %0d ch %0d field %0s expected %0h got %0h",
                     o, i_prim, i_row, x_exp, i_ch, name, expected, got);
            $fatal(1, "span_dda vectors: mismatch");
        end
    endtask

    initial begin
        rst = 1'b1; load = 1'b0; step = 1'b0;
        start = {WMAX{1'b0}}; step_value = {WMAX{1'b0}};

        if (IN_BITS < IN_REC || IN_BITS >= IN_REC + 4 || IN_BITS % 4 != 0) begin
            $display("FAIL parameters: IN_BITS %0d does not pad the %0d-bit input record", IN_BITS, IN_REC);
            $fatal(1, "span_dda vectors: bad parameters");
        end
        if (OUT_BITS < OUT_REC || OUT_BITS >= OUT_REC + 4 || OUT_BITS % 4 != 0) begin
            $display("FAIL parameters: OUT_BITS %0d does not pad the %0d-bit output record", OUT_BITS, OUT_REC);
            $fatal(1, "span_dda vectors: bad parameters");
        end
        if (!$value$plusargs("in=%s", in_name) || !$value$plusargs("out=%s", out_name)) begin
            $display("FAIL usage: +in=span_dda_in.hex +out=span_dda.hex");
            $fatal(1, "span_dda vectors: missing plusargs");
        end
        $readmemh(in_name, mem_in);
        $readmemh(out_name, mem_out);

        // Format checks first: a short file leaves x in the memory, and the pixel loop below must
        // never index past N_OUT.
        total = 0;
        for (i = 0; i < N_IN; i = i + 1) begin
            if (^mem_in[i] === 1'bx) begin
                $display("FAIL input record %0d unreadable (file shorter than N_IN %0d or not hex)", i, N_IN);
                $fatal(1, "span_dda vectors: bad input file");
            end
            decode_in(i);
            if ((rec_in >> IN_REC) != 0 || i_w < 1 || i_w > WMAX || i_count < 1
                || i_start != sext(i_start, mask) || i_step != sext(i_step, mask)) begin
                $display("FAIL input record %0d prim %0d row %0d x0 %0d ch %0d w %0d count %0d: %0s",
                         i, i_prim, i_row, i_x0, i_ch, i_w, i_count,
                         (rec_in >> IN_REC) != 0 ? "padding not zero" :
                         (i_w < 1 || i_w > WMAX) ? "w out of 1..WMAX" :
                         i_count < 1 ? "count 0" : "start or step not sign-extended from w");
                $fatal(1, "span_dda vectors: bad input record");
            end
            total = total + i_count;
        end
        if (total != N_OUT) begin
            $display("FAIL pixel count: input records sum to %0d pixels, N_OUT is %0d", total, N_OUT);
            $fatal(1, "span_dda vectors: pixel count");
        end
        for (o = 0; o < N_OUT; o = o + 1)
            if (^mem_out[o] === 1'bx) begin
                $display("FAIL record %0d unreadable (file shorter than N_OUT %0d or not hex)", o, N_OUT);
                $fatal(1, "span_dda vectors: bad output file");
            end

        @(posedge clk); #1;
        rst = 1'b0;

        o = 0;
        for (i = 0; i < N_IN; i = i + 1) begin
            decode_in(i);
            start = i_start; step_value = i_step;
            load = 1'b1; step = 1'b0;
            // Inputs change 1 time unit after the edge and value is read there: no race with
            // the DUT's sampling edge. Pixel k is on the DUT after 1 load and k step cycles.
            @(posedge clk); #1;
            load = 1'b0; step = 1'b1;
            for (k = 0; k < i_count; k = k + 1) begin
                if (k > 0) begin
                    @(posedge clk); #1;
                end
                decode_out(o);
                x_exp = i_x0 + k;
                if (o_prim != i_prim) fail_field("prim", i_prim, o_prim);
                if (o_row  != i_row)  fail_field("row",  i_row,  o_row);
                if (o_x    != x_exp)  fail_field("x",    x_exp,  o_x);
                if (o_ch   != i_ch)   fail_field("ch",   i_ch,   o_ch);
                if ((o_value & mask) != (value & mask)) begin
                    $display("FAIL record %0d prim %0d row %0d x %0d ch %0d expected %h got %h",
                             o, i_prim, i_row, x_exp, i_ch, o_value & mask, value & mask);
                    $fatal(1, "span_dda vectors: value mismatch");
                end
                if ((rec_out >> OUT_REC) != 0 || o_value != sext(o_value, mask)) begin
                    $display("FAIL record %0d prim %0d row %0d x %0d ch %0d value %h %0s (w %0d)",
                             o, i_prim, i_row, x_exp, i_ch, o_value,
                             (rec_out >> OUT_REC) != 0 ? "padding not zero" : "not sign-extended", i_w);
                    $fatal(1, "span_dda vectors: bad output record");
                end
                o = o + 1;
            end
            step = 1'b0;
        end

        $display("PASS %0d pixels", o);
        $finish;
    end

endmodule
