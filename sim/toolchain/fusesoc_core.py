"""A FuseSoC core (CAPI2) for the exported sensor, with a self-checking test bench.

:func:`core_file` writes ``ridgeflow_sensor.core`` (VLNV ``ridgeflow:ip:<name>:<version>``)
with three targets, each run by Edalize behind ``fusesoc run --target T``:

``lint``   Verilator ``--lint-only -Wall`` (the waivers of
           :data:`ridgeflow.sim.toolchain.export.LINT_WAIVERS`) on the Verilog;
``sim``    Icarus (``-g2005``) on :func:`testbench_verilog`'s bench with the golden
           stream of :mod:`ridgeflow.sim.harness.testbench_vectors`;
``synth``  Yosys ``synth_xilinx`` (Edalize's yosys tool, ``arch: xilinx``; needs a
           native ``yosys`` with Tcl on PATH: Edalize runs it through ``tcl``, which
           YoWASP's Yosys lacks).

The test bench programs the core over AXI4-Lite in the order the C driver does
(``sw/ridgeflow_driver.c``: id, maxima, stop, clear the sticky flags, frame size,
start), drives the video stream with random pauses, takes the flow and mask
streams with random back-pressure, serves the AXI4 master from a memory model (one
burst at a time per direction), compares every flow and mask word with the golden
files, checks the framing (TUSER, TLAST, TKEEP), the frame counters and that no
fatal status flag is set, and ends with ``PASS: ...`` or ``$fatal``.
"""

from __future__ import annotations

from pathlib import Path

from ridgeflow.sim.toolchain.export import LINT_WAIVERS

__all__ = ["core_file", "testbench_verilog", "write_hex_vectors", "TB_NAME", "FATAL_STATUS"]

TB_NAME = "ridgeflow_sensor_tb"
#: Status flags the bench treats as failures (never set on a clean stream).
FATAL_STATUS = ("flow_error", "store_axi_error", "store_sync_error", "obstacle_error")


def write_hex_vectors(vectors, out_dir) -> list[Path]:
    """The bench's ``$readmemh`` files from ``vectors``
    (:func:`ridgeflow.sim.harness.testbench_vectors.testbench_vectors`):

    ``video.hex``  one pixel per line, ``{eol, sof, data[7:0]}`` (10 bits);
    ``flow.hex``   one output pixel per line, ``{care[7:0], tdata[39:0]}``;
    ``mask.hex``   one mask pixel per line, ``tdata[7:0]`` (with masks).
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    files = [out_dir / "video.hex", out_dir / "flow.hex"]
    files[0].write_text("".join(f"{eol << 9 | sof << 8 | d:03x}\n"
                                for d, sof, eol in vectors["video"]))
    files[1].write_text("".join(f"{care:02x}{w:010x}\n" for care, w in vectors["flow"]))
    if vectors["mask"] is not None:
        files.append(out_dir / "mask.hex")
        files[2].write_text("".join(f"{w:02x}\n" for w in vectors["mask"]))
    return files


def core_file(name, version, verilog, tb_files, vectors, description, sim=True,
              bench=None) -> str:
    """The CAPI2 text; paths relative to the .core file.  The golden vectors are copied
    into the simulator's directory (``copyto``: ``$readmemh`` opens them by their bare
    names).  ``sim=False``: no bench, no ``sim`` target.  ``bench``: the bench summary of
    :func:`ridgeflow.sim.toolchain.package.package` (frames, size, the module it
    simulates), for the ``sim`` target's description; when its module is not ``name``,
    the bench's own build of the IP is the first of ``tb_files`` and ``sim`` compiles it
    instead of ``rtl``.

    The core, every target and (as comments: CAPI2 filesets take no ``description``)
    every fileset say what they are.
    """
    waivers = "".join(f"\n        - {w}" for w in LINT_WAIVERS)

    def files(paths):
        return "".join(f"\n      - {p}" for p in paths)

    own_build = bench is not None and bench["module"] != name
    dut_files, bench_files = (tb_files[:1], tb_files[1:]) if own_build else ([], tb_files)
    copied = "".join(f"\n      - {p}: {{copyto: {p.rsplit('/', 1)[-1]}}}" for p in vectors)
    what = (f"{bench['frames']} frames of {bench['width']}x{bench['height']}"
            if bench is not None else "the golden stream")
    dut_set = f"""
  # The IP generated at the bench's frame size ({bench['width']}x{bench['height']}; same
  # configuration, data width and reset), module {bench['module']}: what the sim
  # target simulates, since the obstacle pipeline takes one frame size.
  bench_rtl:
    files:{files(dut_files)}
    file_type: verilogSource""" if sim and own_build else ""
    bench_set = f"""{dut_set}
  # The self-checking test bench ({TB_NAME}).
  tb:
    files:{files(bench_files)}
    file_type: verilogSource
  # Its golden stream ({what}), read by $readmemh from the simulator's directory.
  vectors:
    files:{copied}
    file_type: user""" if sim else ""
    sim_target = f"""
  sim:
    description: "Icarus: the self-checking bench on {what} of {bench['module'] if bench
                  else name}, every flow and mask word against the golden models; ends
                  with PASS or $fatal"
    default_tool: icarus
    filesets: [{'bench_rtl' if own_build else 'rtl'}, tb, vectors]
    toplevel: {TB_NAME}
    tools:
      icarus:
        iverilog_options: [-g2005]""" if sim else ""
    return f"""CAPI=2:
# Generated by `ridgeflow package`; the Verilog has no parameters (they are fixed at
# generation, see component.xml).
name: ridgeflow:ip:{name}:{version}
description: "{description}"

filesets:
  # The sensor's Verilog (top {name}), every port with Vivado's interface attributes.
  rtl:
    files:{files([verilog])}
    file_type: verilogSource{bench_set}

targets:
  default: &default
    description: "The sensor's Verilog, top {name}"
    filesets: [rtl]
    toplevel: {name}
  lint:
    <<: *default
    description: "Verilator lint (-Wall, the generator's waivers) of the sensor's Verilog"
    default_tool: verilator
    tools:
      verilator:
        mode: lint-only
        verilator_options:
        - -Wall{waivers}{sim_target}
  synth:
    <<: *default
    description: "Yosys synth_xilinx of the sensor's Verilog (a native yosys with Tcl on
                  PATH)"
    default_tool: yosys
    tools:
      yosys:
        arch: xilinx
"""


def testbench_verilog(name, top, regs, width, height, n_frames, n_flow_words, n_mask_words,
                      mem_bytes, vblank=8, seed=1) -> str:
    """The self-checking Verilog bench of module ``name`` (a :class:`SensorTop` ``top``
    exported as ``name``); ``regs``: the register map (``Register`` list)."""
    addr = {r.name: r.addr for r in regs}
    status = next(r for r in regs if r.name == "status")
    bit = {f.name: f.lsb for f in status.fields}
    fatal = sum(1 << bit[n] for n in FATAL_STATUS if n in bit)
    axi = dict(top.interfaces()[[b.name for b in top.interfaces()].index("m_axi")].parameters)
    dw, aw, idw = axi["DATA_WIDTH"], axi["ADDR_WIDTH"], axi["ID_WIDTH"]
    nbytes = dw // 8
    depth = -(-mem_bytes // nbytes)
    masks = top.sensor.obstacles is not None
    clk, rst = top.clock_port, top.reset_port
    rst_on, rst_off = ("1'b0", "1'b1") if top.reset == "aresetn" else ("1'b1", "1'b0")
    mask_ports = (".m_axis_mask_tdata(mask_tdata), .m_axis_mask_tuser(mask_tuser), "
                  ".m_axis_mask_tlast(mask_tlast), .m_axis_mask_tvalid(mask_tvalid), "
                  ".m_axis_mask_tready(mask_tready), .m_axis_mask_tkeep(mask_tkeep),"
                  if masks else "")
    return f"""// {TB_NAME}: self-checking bench of {name} (generated by `ridgeflow package`).
// {n_frames} frames of {width}x{height} from video.hex; flow and masks compared word for
// word with flow.hex / mask.hex (the golden models); registers programmed as the C
// driver does; random input pauses and output back-pressure; AXI4 memory model.
`timescale 1ns/1ps
module {TB_NAME};
  localparam W = {width}, H = {height}, FRAMES = {n_frames}, VBLANK = {vblank};
  localparam NFLOW = {n_flow_words}, NMASK = {n_mask_words};
  localparam DW = {dw}, NB = {nbytes}, AW = {aw}, IDW = {idw}, DEPTH = {depth};
  localparam LB = {(nbytes).bit_length() - 1};
  localparam TIMEOUT = {4 * (n_frames + 4) * (height + vblank) * width + 20000};
  localparam HELD = {8 * width * height + 2000};   // the input may be held this long at most

  reg clk = 0, rst = {rst_on};
  always #5 clk = ~clk;

  // video in
  reg [7:0] v_tdata = 0; reg v_tuser = 0, v_tlast = 0, v_tvalid = 0; wire v_tready;
  // flow and mask out
  wire [39:0] f_tdata; wire [4:0] f_tkeep; wire f_tuser, f_tlast, f_tvalid; reg f_tready = 0;
  wire [7:0] mask_tdata; wire mask_tkeep, mask_tuser, mask_tlast, mask_tvalid;
  reg mask_tready = 0;
  // AXI4-Lite
  reg [7:0] c_awaddr = 0, c_araddr = 0; reg c_awvalid = 0, c_wvalid = 0, c_bready = 0;
  reg c_arvalid = 0, c_rready = 0; reg [31:0] c_wdata = 0;
  wire c_awready, c_wready, c_bvalid, c_arready, c_rvalid; wire [1:0] c_bresp, c_rresp;
  wire [31:0] c_rdata;
  // AXI4 master
  wire [IDW-1:0] awid, arid; wire [AW-1:0] awaddr, araddr; wire [7:0] awlen, arlen;
  wire [2:0] awsize, arsize, awprot, arprot; wire [1:0] awburst, arburst;
  wire awlock, arlock; wire [3:0] awcache, arcache, awqos, arqos;
  wire awvalid, arvalid, wvalid, wlast, bready, rready; wire [DW-1:0] wdata;
  wire [NB-1:0] wstrb;
  reg awready = 0, wready = 0, arready = 0, bvalid = 0, rvalid = 0, rlast = 0;
  reg [IDW-1:0] bid = 0, rid = 0; reg [DW-1:0] rdata = 0;

  {name} dut (
    .{clk}(clk), .{rst}(rst),
    .s_axis_video_tdata(v_tdata), .s_axis_video_tuser(v_tuser),
    .s_axis_video_tlast(v_tlast), .s_axis_video_tvalid(v_tvalid),
    .s_axis_video_tready(v_tready),
    .m_axis_flow_tdata(f_tdata), .m_axis_flow_tuser(f_tuser), .m_axis_flow_tlast(f_tlast),
    .m_axis_flow_tvalid(f_tvalid), .m_axis_flow_tready(f_tready), .m_axis_flow_tkeep(f_tkeep),
    {mask_ports}
    .s_axi_ctrl_awaddr(c_awaddr), .s_axi_ctrl_awprot(3'd0), .s_axi_ctrl_awvalid(c_awvalid),
    .s_axi_ctrl_awready(c_awready), .s_axi_ctrl_wdata(c_wdata), .s_axi_ctrl_wstrb(4'hf),
    .s_axi_ctrl_wvalid(c_wvalid), .s_axi_ctrl_wready(c_wready), .s_axi_ctrl_bresp(c_bresp),
    .s_axi_ctrl_bvalid(c_bvalid), .s_axi_ctrl_bready(c_bready),
    .s_axi_ctrl_araddr(c_araddr), .s_axi_ctrl_arprot(3'd0), .s_axi_ctrl_arvalid(c_arvalid),
    .s_axi_ctrl_arready(c_arready), .s_axi_ctrl_rdata(c_rdata), .s_axi_ctrl_rresp(c_rresp),
    .s_axi_ctrl_rvalid(c_rvalid), .s_axi_ctrl_rready(c_rready),
    .m_axi_awid(awid), .m_axi_awaddr(awaddr), .m_axi_awlen(awlen), .m_axi_awsize(awsize),
    .m_axi_awburst(awburst), .m_axi_awlock(awlock), .m_axi_awcache(awcache),
    .m_axi_awprot(awprot), .m_axi_awqos(awqos), .m_axi_awvalid(awvalid),
    .m_axi_awready(awready), .m_axi_wdata(wdata), .m_axi_wstrb(wstrb), .m_axi_wlast(wlast),
    .m_axi_wvalid(wvalid), .m_axi_wready(wready), .m_axi_bid(bid), .m_axi_bresp(2'd0),
    .m_axi_bvalid(bvalid), .m_axi_bready(bready),
    .m_axi_arid(arid), .m_axi_araddr(araddr), .m_axi_arlen(arlen), .m_axi_arsize(arsize),
    .m_axi_arburst(arburst), .m_axi_arlock(arlock), .m_axi_arcache(arcache),
    .m_axi_arprot(arprot), .m_axi_arqos(arqos), .m_axi_arvalid(arvalid),
    .m_axi_arready(arready), .m_axi_rid(rid), .m_axi_rdata(rdata), .m_axi_rresp(2'd0),
    .m_axi_rlast(rlast), .m_axi_rvalid(rvalid), .m_axi_rready(rready));

  // -- golden vectors ----------------------------------------------------------------
  reg [9:0] video [0:FRAMES*W*H-1];
  reg [47:0] flow_exp [0:NFLOW-1];
  reg [7:0] mask_exp [0:(NMASK > 0 ? NMASK : 1)-1];
  integer errors = 0, cycle = 0;
  initial begin
    $readmemh("video.hex", video);
    $readmemh("flow.hex", flow_exp);
    if (NMASK > 0) $readmemh("mask.hex", mask_exp);
  end
  integer held = 0, p = 0;
  always @(posedge clk) begin
    cycle <= cycle + 1;
    held <= v_tvalid && !v_tready ? held + 1 : 0;
    if (cycle > TIMEOUT || held > HELD) begin
      $display("FAIL: %s after %0d cycles: %0d pixels sent, %0d flow and %0d mask words",
               held > HELD ? "video input held" : "timeout", cycle, p, fn, mn);
      $fatal(1, "hang");
    end
  end

  // -- random pauses (xorshift) --------------------------------------------------------
  reg [31:0] lfsr = 32'h{seed * 0x9E3779B9 & 0xFFFFFFFF or 1:08x};
  always @(posedge clk) lfsr <= lfsr ^ (lfsr << 13) ^ (lfsr >> 17) ^ (lfsr << 5);
  always @(posedge clk) begin
    f_tready <= lfsr[3:2] != 2'b00;       // 3/4 of the cycles
    mask_tready <= lfsr[7:6] != 2'b00;
  end

  // -- AXI4 memory: one read and one write burst at a time -------------------------------
  reg [DW-1:0] mem [0:DEPTH-1];
  integer i, wcount = 0, rcount = 0;
  reg [AW-1:0] waddr, raddr; reg [7:0] rleft; reg wbusy = 0, rbusy = 0;
  initial for (i = 0; i < DEPTH; i = i + 1) mem[i] = 0;
  always @(posedge clk) begin
    awready <= !wbusy && !bvalid;
    if (awvalid && awready) begin
      wbusy <= 1; waddr <= awaddr; bid <= awid; awready <= 0;
    end
    wready <= wbusy;
    if (wvalid && wready) begin
      for (i = 0; i < NB; i = i + 1)
        if (wstrb[i]) mem[(waddr >> LB) % DEPTH][8*i +: 8] <= wdata[8*i +: 8];
      waddr <= waddr + NB; wcount <= wcount + 1;
      if (wlast) begin wbusy <= 0; wready <= 0; bvalid <= 1; end
    end
    if (bvalid && bready) bvalid <= 0;
    arready <= !rbusy;
    if (arvalid && arready) begin
      rbusy <= 1; raddr <= araddr; rleft <= arlen; rid <= arid; arready <= 0;
    end
    if (rbusy && (!rvalid || rready)) begin
      if (rvalid && rlast) begin
        rvalid <= 0; rbusy <= 0; rlast <= 0;
      end else begin
        rvalid <= 1; rdata <= mem[(raddr >> LB) % DEPTH]; rlast <= rleft == 0;
        raddr <= raddr + NB; rleft <= rleft - 1; rcount <= rcount + 1;
      end
    end else if (rvalid && rready) begin
      rvalid <= 0;
    end
  end

  // -- output checkers -------------------------------------------------------------------
  integer fn = 0, mn = 0;
  always @(posedge clk) if (f_tvalid && f_tready) begin
    if (fn >= NFLOW) begin
      errors = errors + 1; $display("FAIL: flow word %0d beyond the expected %0d", fn, NFLOW);
    end else begin
      if (flow_exp[fn][40] ? f_tdata !== flow_exp[fn][39:0] : f_tdata[32] !== 1'b0) begin
        errors = errors + 1;
        if (errors < 10) $display("mismatch: flow frame %0d row %0d col %0d: %h, expected %h%s",
          fn / (W*H), (fn / W) % H, fn % W, f_tdata, flow_exp[fn][39:0],
          flow_exp[fn][40] ? "" : " (start-up: valid must be 0)");
      end
      if (f_tuser !== (fn % (W*H) == 0) || f_tlast !== (fn % W == W - 1) || f_tkeep !== 5'h1f) begin
        errors = errors + 1;
        if (errors < 10) $display("framing: flow word %0d tuser %b tlast %b tkeep %h", fn,
                                  f_tuser, f_tlast, f_tkeep);
      end
    end
    fn = fn + 1;
  end
  always @(posedge clk) if (NMASK > 0 && mask_tvalid && mask_tready) begin
    if (mn >= NMASK) begin
      errors = errors + 1; $display("FAIL: mask word %0d beyond the expected %0d", mn, NMASK);
    end else begin
      if (mask_tdata !== mask_exp[mn]) begin
        errors = errors + 1;
        if (errors < 10) $display("mismatch: mask frame %0d row %0d col %0d: %h, expected %h",
          mn / (W*H), (mn / W) % H, mn % W, mask_tdata, mask_exp[mn]);
      end
      if (mask_tuser !== (mn % (W*H) == 0) || mask_tlast !== (mn % W == W - 1) || mask_tkeep !== 1'b1) begin
        errors = errors + 1;
        if (errors < 10) $display("framing: mask word %0d", mn);
      end
    end
    mn = mn + 1;
  end

  // -- AXI4-Lite tasks -------------------------------------------------------------------
  task axil_write(input [7:0] a, input [31:0] d);
    begin
      @(negedge clk); c_awaddr = a; c_wdata = d; c_awvalid = 1; c_wvalid = 1; c_bready = 1;
      @(posedge clk); while (!(c_awready && c_wready)) @(posedge clk);
      @(negedge clk); c_awvalid = 0; c_wvalid = 0;
      @(posedge clk); while (!c_bvalid) @(posedge clk);
      if (c_bresp !== 2'b00) begin errors = errors + 1; $display("FAIL: write %h: bresp %b", a, c_bresp); end
      @(negedge clk); c_bready = 0;
    end
  endtask
  task axil_read(input [7:0] a, output [31:0] d);
    begin
      @(negedge clk); c_araddr = a; c_arvalid = 1; c_rready = 1;
      @(posedge clk); while (!c_arready) @(posedge clk);
      @(negedge clk); c_arvalid = 0;
      @(posedge clk); while (!c_rvalid) @(posedge clk);
      d = c_rdata;
      if (c_rresp !== 2'b00) begin errors = errors + 1; $display("FAIL: read %h: rresp %b", a, c_rresp); end
      @(negedge clk); c_rready = 0;
    end
  endtask

  // -- the run ---------------------------------------------------------------------------
  integer k, line;
  reg [31:0] value, status;
  initial begin
    repeat (10) @(posedge clk);
    @(negedge clk) rst = {rst_off};
    repeat (5) @(posedge clk);
    // The C driver's ridgeflow_init, ridgeflow_set_frame_size, ridgeflow_start.
    axil_read(8'h{addr['id']:02x}, value);
    if (value !== 32'h{next(r.reset for r in regs if r.name == 'id'):08x}) begin
      $display("FAIL: id %h", value); $fatal(1, "id");
    end
    axil_read(8'h{addr['max_size']:02x}, value);
    if (value !== (W | H << 16)) begin $display("FAIL: max_size %h", value); errors = errors + 1; end
    axil_write(8'h{addr['control']:02x}, 0);
    axil_read(8'h{addr['status']:02x}, status);
    axil_write(8'h{addr['status']:02x}, status);
    axil_write(8'h{addr['frame_size']:02x}, W | H << 16);
    axil_write(8'h{addr['control']:02x}, 1);
    // The frames, each followed by vertical blanking; random pauses of the input.
    p = 0;
    for (k = 0; k < FRAMES; k = k + 1) begin
      for (line = 0; line < W * H; line = line + 1) begin
        @(negedge clk);
        while (lfsr[1:0] == 2'b00) begin v_tvalid = 0; @(negedge clk); end
        {{v_tlast, v_tuser, v_tdata}} = video[p]; v_tvalid = 1;
        @(posedge clk); while (!v_tready) @(posedge clk);
        p = p + 1;
      end
      @(negedge clk) v_tvalid = 0;
      $display("frame %0d sent at cycle %0d (%0d flow words, %0d mask words out)", k, cycle,
               fn, mn);
      repeat (VBLANK * W) @(posedge clk);
    end
    while (fn < NFLOW || mn < NMASK) @(posedge clk);
    repeat (8 * W) @(posedge clk);
    // The C driver's ridgeflow_status, ridgeflow_read_counters, ridgeflow_clear_status.
    axil_read(8'h{addr['status']:02x}, status);
    if (status & {fatal}) begin errors = errors + 1; $display("FAIL: status %h", status); end
    axil_read(8'h{addr['frames_in']:02x}, value);
    if (value !== FRAMES) begin errors = errors + 1; $display("FAIL: frames_in %0d", value); end
    axil_read(8'h{addr['frames_flow']:02x}, value);
    if (value !== FRAMES) begin errors = errors + 1; $display("FAIL: frames_flow %0d", value); end
    axil_read(8'h{addr['frames_bad']:02x}, value);
    if (value !== 0) begin errors = errors + 1; $display("FAIL: frames_bad %0d", value); end
    axil_write(8'h{addr['status']:02x}, status);
    axil_read(8'h{addr['status']:02x}, value);
    if (value !== 0) begin errors = errors + 1; $display("FAIL: status %h after clearing", value); end
    if (fn != NFLOW || mn != NMASK) errors = errors + 1;
    if (errors) begin
      $display("FAIL: %0d errors (%0d flow words, %0d mask words)", errors, fn, mn);
      $fatal(1, "mismatch");
    end
    $display("PASS: %0d frames of %0dx%0d, %0d flow words and %0d mask words bit-exact, %0d cycles, %0d read and %0d write beats",
             FRAMES, W, H, fn, mn, cycle, rcount, wcount);
    $finish;
  end
endmodule
"""
