// Behavioural model of a pipelined ZBT SRAM part with one shared data bus, for simulation only
// (docs/sram.md, "On a board"). It is the board-level counterpart of zbt_sram.v: what the board
// wrapper hdl/zbt.py drives.
//
// 2**ADDR_BITS words of 32 bits, four byte-write strobes. Controls are active-low and sampled at
// every rising edge: with ce_n and ld_n low, the edge takes a command (we_n low: a write, with its
// byte strobes bw_n; high: a read). A read taken at edge E is driven on dq from edge E + 1 until
// edge E + 2, where the controller samples it (while oe_n is low); a write taken at edge E takes
// its data from dq at edge E + 2. So both directions use the bus in the same cycle relative to their
// command, and any sequence of reads and writes runs without idle cycles. A read returns the data of
// every write taken before it.
//
// `faults` (model only) counts what a real part would make undefined: a write whose data has x or z
// bits when it is sampled, and cycles in which someone else drives dq while the part drives it.
module zbt_device #(
    parameter ADDR_BITS = 20
) (
    input  wire                 clk,
    input  wire [ADDR_BITS-1:0] a,
    inout  wire [31:0]          dq,
    input  wire                 ce_n,
    input  wire                 we_n,
    input  wire [3:0]           bw_n,
    input  wire                 ld_n,
    input  wire                 oe_n,
    output reg  [31:0]          faults
);
    reg [31:0] mem [0:(1 << ADDR_BITS) - 1];
    reg                 c1_valid, c1_write, c2_valid, c2_write;
    reg [ADDR_BITS-1:0] c1_addr, c2_addr;
    reg [3:0]           c1_bw, c2_bw;
    reg [31:0]          out_reg;
    reg                 drive;
    integer i;

    initial begin
        for (i = 0; i < (1 << ADDR_BITS); i = i + 1)
            mem[i] = 32'h0;
        c1_valid = 0; c2_valid = 0; c1_write = 0; c2_write = 0;
        c1_addr = 0; c2_addr = 0; c1_bw = 0; c2_bw = 0;
        out_reg = 0; drive = 0; faults = 0;
    end

    assign dq = (drive && !oe_n) ? out_reg : 32'bz;

    always @(posedge clk) begin
        // The write taken two edges ago takes its data now, before this edge's read looks at memory.
        if (c2_valid && c2_write) begin
            if (^dq === 1'bx)
                faults = faults + 1;
            if (c2_bw[0]) mem[c2_addr][7:0]   = dq[7:0];
            if (c2_bw[1]) mem[c2_addr][15:8]  = dq[15:8];
            if (c2_bw[2]) mem[c2_addr][23:16] = dq[23:16];
            if (c2_bw[3]) mem[c2_addr][31:24] = dq[31:24];
        end
        drive <= c1_valid && !c1_write;
        if (c1_valid && !c1_write)
            out_reg <= mem[c1_addr];
        c2_valid <= c1_valid; c2_write <= c1_write; c2_addr <= c1_addr; c2_bw <= c1_bw;
        c1_valid <= !ce_n && !ld_n; c1_write <= !we_n; c1_addr <= a; c1_bw <= ~bw_n;
    end

    // Mid-cycle, when every driver has settled: the part's own data must be what the bus carries.
    always @(negedge clk)
        if (drive && !oe_n && dq !== out_reg)
            faults <= faults + 1;
endmodule
