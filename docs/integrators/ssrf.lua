-- Wireshark / tshark dissector for SSRF v2, the reduced point cloud seamstream sends to the robot
-- (docs/robot_link.md). Heuristic on UDP: any datagram starting with "SSRF" version 2.
--   tshark -X lua_script:docs/integrators/ssrf.lua -r capture.pcap -Y ssrf
-- It checks what the robot checks before it trusts a frame: the CRC-32C, and that the records (cell
-- records in a cloud frame, seam records in a seam frame, none in a heartbeat; a packed cloud's range
-- code, decoded point by point) fill the payload exactly and add up to the header's counts. A bad frame is marked (expert info, and
-- ssrf.crc32c.good / ssrf.counts.good false): filter with -Y "ssrf.bad"; seam vertices with
-- -Y ssrf.seam, heartbeats with -Y "ssrf.kind == 2".
local ssrf = Proto("ssrf", "seamstream reduced frame")

local f = ssrf.fields
f.magic      = ProtoField.string("ssrf.magic", "Magic")
f.version    = ProtoField.uint8("ssrf.version", "Version")
f.flags      = ProtoField.uint8("ssrf.flags", "Flags", base.HEX)
f.auth       = ProtoField.bool("ssrf.authenticated", "Authenticated", 8, nil, 0x01)
local kinds = {[0] = "cloud", [1] = "seam", [2] = "heartbeat", [3] = "extended"}
f.kind       = ProtoField.uint8("ssrf.kind", "Kind", base.DEC, kinds, 0x06)
f.key_check  = ProtoField.uint16("ssrf.key_check", "Key check", base.HEX)
f.scan_id    = ProtoField.uint32("ssrf.scan_id", "Scan id")
f.sequence   = ProtoField.uint32("ssrf.sequence", "Frame sequence (freshness, low 32 bits)")
f.timestamp  = ProtoField.uint64("ssrf.timestamp_ns", "Timestamp (ns)")
f.travel_min = ProtoField.int32("ssrf.travel_min_um", "Travel span start (um)")
f.travel_max = ProtoField.int32("ssrf.travel_max_um", "Travel span end (um)")
f.quantum    = ProtoField.uint32("ssrf.quantum_nm", "Quantum (nm)")
f.cells      = ProtoField.uint16("ssrf.cells", "Cells")
f.points     = ProtoField.uint16("ssrf.points", "Points")
f.cell       = ProtoField.bytes("ssrf.cell", "Cell record")
f.packed_axis = ProtoField.uint8("ssrf.packed.axis", "Packed cloud: travel axis", base.DEC, {[0] = "x", [1] = "y", [2] = "z"})
f.run        = ProtoField.bytes("ssrf.run", "Run of one class (packed cloud)")
f.cell_class = ProtoField.uint8("ssrf.cell.class", "Class", base.DEC, {[0] = "flat", [1] = "steep"})
f.cell_count = ProtoField.uint32("ssrf.cell.points", "Points in cell")
f.seam       = ProtoField.bytes("ssrf.seam", "Seam record")
f.seam_side  = ProtoField.int8("ssrf.seam.side", "Side")
f.seam_events = ProtoField.uint8("ssrf.seam.events", "Events (1 start, 2 end, 4 tack, 8 gap, 16 lost)", base.HEX)
f.seam_geom  = ProtoField.bool("ssrf.seam.geometry", "Geometry present")
f.seam_leg_f = ProtoField.float("ssrf.seam.leg_flange_mm", "Leg on the flange (mm)")
f.seam_leg_w = ProtoField.float("ssrf.seam.leg_web_mm", "Leg on the web (mm)")
f.seam_quality = ProtoField.float("ssrf.seam.quality", "Quality")
f.mac        = ProtoField.bytes("ssrf.mac", "MAC (truncated)")
f.crc        = ProtoField.uint32("ssrf.crc32c", "CRC-32C", base.HEX)
f.crc_good   = ProtoField.bool("ssrf.crc32c.good", "CRC-32C good")
f.counts_good = ProtoField.bool("ssrf.counts.good", "Cell and point counts good")
f.bad        = ProtoField.bool("ssrf.bad", "Bad frame (the robot rejects it)")

local e_crc = ProtoExpert.new("ssrf.crc32c.bad", "CRC-32C does not match the frame", expert.group.CHECKSUM, expert.severity.ERROR)
local e_counts = ProtoExpert.new("ssrf.counts.bad", "Cell records disagree with the header's counts", expert.group.MALFORMED,
                                 expert.severity.ERROR)
ssrf.experts = {e_crc, e_counts}

-- CRC-32C (Castagnoli, reflected polynomial 0x82F63B78), table-driven.
local crc_table = {}
for i = 0, 255 do
  local c = i
  for _ = 1, 8 do
    if bit32.band(c, 1) == 1 then c = bit32.bxor(bit32.rshift(c, 1), 0x82F63B78) else c = bit32.rshift(c, 1) end
  end
  crc_table[i] = c
end
local function crc32c(bytes, n)
  local c = 0xFFFFFFFF
  for i = 0, n - 1 do
    c = bit32.bxor(crc_table[bit32.band(bit32.bxor(c, bytes:get_index(i)), 0xFF)], bit32.rshift(c, 8))
  end
  return bit32.bxor(c, 0xFFFFFFFF)
end

local HEADER = 40

-- LEB128 varint at offset o of a TvbRange-backed ByteArray; returns value, next offset (nil on overrun).
local function varint(bytes, o, limit)
  local v, shift = 0, 0
  while o < limit do
    local b = bytes:get_index(o)
    v = v + (b % 128) * (2 ^ shift)
    o = o + 1
    if b < 128 then return v, o end
    shift = shift + 7
    if shift > 63 then return nil end
  end
  return nil
end

-- The packed cloud (kind 3, payload byte 0..2), decoded as docs/robot_link.md "Packed cloud" says:
-- an LZMA-style range code of the points along their scanlines. Returns the class runs as
-- {count, class} pairs, or nil when the code is malformed (overrun, bytes left, a bad length).
local TWO32 = 4294967296
local function packed(bytes, o, stop, npoints)
  local range, code, bad = 0xFFFFFFFF, 0, false
  local function byte()
    if o >= stop then bad = true; o = o + 1; return 0 end
    local b = bytes:get_index(o); o = o + 1; return b
  end
  for _ = 1, 4 do code = code * 256 + byte() end
  local function normalize()
    while range < 16777216 do range = range * 256; code = (code * 256 + byte()) % TWO32 end
  end
  local function bit(m, i)
    local p = m[i] or 2048
    local bound = math.floor(range / 4096) * p
    local b
    if code < bound then range = bound; m[i] = p + math.floor((4096 - p) / 16); b = 0
    else code = code - bound; range = range - bound; m[i] = p - math.floor(p / 16); b = 1 end
    normalize()
    return b
  end
  local function direct()
    range = math.floor(range / 2)
    local b = 0
    if code >= range then code = code - range; b = 1 end
    normalize()
    return b
  end
  local function model() return {len = {}, m1 = {}, m2 = {}} end
  local function value(m)
    local node = 1
    for _ = 1, 6 do node = node * 2 + bit(m.len, node) end
    local n = node - 64
    if n > 33 then bad = true; return 0 end
    if n < 2 then return n end
    local t1 = bit(m.m1, n)
    local v = 2 + t1
    if n >= 3 then
      v = v * 2 + bit(m.m2, n * 2 + t1)
      for _ = 1, n - 3 do v = v * 2 + direct() end
    end
    return v
  end
  local function signed(m, sm, si)
    local v = value(m)
    if v ~= 0 and bit(sm, si) == 1 then v = -v end
    return v
  end
  local function bitlen(v) local n = 0; while v >= 1 do n = n + 1; v = math.floor(v / 2) end; return n end
  local function trunc(x) if x < 0 then return -math.floor(-x) end return math.floor(x) end
  local first = {model(), model(), model()}
  local line_dt, line_u = model(), {model(), model()}
  local along, perp = {model(), model(), model()}, {model(), model(), model(), model()}
  local new_line, class, sign_dt, sign_line, sign_along, sign_perp = {}, {}, {}, {}, {}, {}
  local p1, p2, line0, last = nil, nil, nil, {1, 0}
  local on_line, ac, pc = false, 0, 0
  local runs = {}
  for n = 1, npoints do
    local q
    if n == 1 then
      q = {}
      for k = 1, 3 do
        local z = value(first[k])
        q[k] = (z % 2 == 1) and -math.floor(z / 2) or math.floor(z / 2)
      end
      line0 = q
    elseif bit(new_line, on_line and 1 or 0) == 1 then
      local dt = value(line_dt) + 1
      if bit(sign_dt, 0) == 1 then dt = -dt end
      q = {p1[1] + dt, line0[2] + signed(line_u[1], sign_line, 0), line0[3] + signed(line_u[2], sign_line, 1)}
      line0 = q
      on_line = false
    else
      local D = on_line and {p1[2] - p2[2], p1[3] - p2[3]} or last
      local i, j = 1, 2
      if math.abs(D[2]) > math.abs(D[1]) then i, j = 2, 1 end
      local sg = D[i] < 0 and -1 or 1
      local A = signed(along[ac + 1], sign_along, ac)
      local s = {}
      s[i] = A * sg
      local L = bitlen(math.abs(A))
      local k = L <= 4 and 0 or L <= 6 and 1 or L <= 8 and 2 or 3
      local P = signed(perp[k + 1], sign_perp, k)
      local pred = 0
      if D[i] ~= 0 and math.abs(s[i]) < 1048576 and math.abs(D[j]) < 1048576 then pred = trunc(s[i] * D[j] / D[i]) end
      s[j] = P + pred
      q = {p1[1], p1[2] + s[1], p1[3] + s[2]}
      ac = L <= 5 and 0 or L <= 8 and 1 or 2
      last = s
      on_line = true
    end
    local c = bit(class, pc)
    pc = c
    for k = 1, 3 do if math.abs(q[k]) > 2147483647 then bad = true end end
    if bad then return nil end
    if #runs == 0 or runs[#runs][2] ~= c then runs[#runs + 1] = {0, c} end
    runs[#runs][1] = runs[#runs][1] + 1
    p2, p1 = p1, q
  end
  if o ~= stop then return nil end
  return runs
end

local function dissect(tvb, pinfo, tree)
  local len = tvb:len()
  if len < HEADER + 4 then return 0 end
  if tvb(0, 4):string() ~= "SSRF" or tvb(4, 1):uint() ~= 2 then return 0 end
  pinfo.cols.protocol = "SSRF"
  local t = tree:add(ssrf, tvb(), "seamstream reduced frame")
  t:add(f.magic, tvb(0, 4))
  t:add(f.version, tvb(4, 1))
  local flags = tvb(5, 1):uint()
  t:add(f.flags, tvb(5, 1))
  t:add(f.auth, tvb(5, 1))
  t:add(f.kind, tvb(5, 1))
  local kind = math.floor(flags / 2) % 4
  t:add_le(f.key_check, tvb(6, 2))
  t:add_le(f.scan_id, tvb(8, 4))
  t:add_le(f.sequence, tvb(12, 4))
  t:add_le(f.timestamp, tvb(16, 8))
  t:add_le(f.travel_min, tvb(24, 4))
  t:add_le(f.travel_max, tvb(28, 4))
  t:add_le(f.quantum, tvb(32, 4))
  t:add_le(f.cells, tvb(36, 2))
  t:add_le(f.points, tvb(38, 2))
  local trailer = 4 + ((flags % 2 == 1) and 8 or 0)
  local payload_end = len - trailer
  local bytes = tvb(0, len):bytes()
  local o = HEADER
  local cells, points, complete = 0, 0, true
  if kind == 0 then
    -- Cell records: three zigzag origin deltas, (count << 1 | class), then count x 3 offsets.
    while o < payload_end do
      local start = o
      local ok = true
      for _ = 1, 3 do
        local _, n = varint(bytes, o, payload_end)
        if not n then ok = false break end
        o = n
      end
      if not ok then complete = false break end
      local cc, n = varint(bytes, o, payload_end)
      if not n then complete = false break end
      o = n
      local count, class = math.floor(cc / 2), cc % 2
      for _ = 1, count * 3 do
        local _, m = varint(bytes, o, payload_end)
        if not m then ok = false break end
        o = m
      end
      if not ok then complete = false break end
      local ct = t:add(f.cell, tvb(start, o - start))
      ct:add(f.cell_class, class)
      ct:add(f.cell_count, count)
      cells = cells + 1
      points = points + count
    end
  elseif kind == 1 then
    -- Seam records: head (side, events, geometry), travel and time deltas, then with geometry
    -- nine zigzag varints (root, toes), 17 fixed bytes (direction, legs, convexity, gap, quality, tangent)
    -- and the joints varint.
    while o < payload_end do
      local start = o
      local head = bytes:get_index(o)
      o = o + 1
      local ok = true
      local geom = math.floor(head / 64) % 2 == 1
      for _ = 1, geom and 11 or 2 do
        local _, n = varint(bytes, o, payload_end)
        if not n then ok = false break end
        o = n
      end
      local legs_at = o + 4
      if ok and geom then
        if o + 17 > payload_end then ok = false else o = o + 17 end
        if ok then
          local _, n = varint(bytes, o, payload_end)
          if not n then ok = false else o = n end
        end
      end
      if not ok then complete = false break end
      local st = t:add(f.seam, tvb(start, o - start))
      st:add(f.seam_side, (head % 2 == 1) and 1 or -1)
      st:add(f.seam_events, math.floor(head / 2) % 32)
      st:add(f.seam_geom, geom)
      if geom then
        st:add(f.seam_leg_f, tvb(legs_at, 2):le_uint() / 100)
        st:add(f.seam_leg_w, tvb(legs_at + 2, 2):le_uint() / 100)
        st:add(f.seam_quality, tvb(legs_at + 8, 1):uint() / 255)
      end
      cells = cells + 1
    end
  elseif kind == 2 then
    complete = o == payload_end
  elseif kind == 3 and o < payload_end and tvb(o, 1):uint() <= 2 then
    t:add(f.packed_axis, tvb(o, 1))
    local runs = packed(bytes, o + 1, payload_end, tvb(38, 2):le_uint())
    if runs then
      for _, r in ipairs(runs) do
        local rt = t:add(f.run, tvb(o + 1, payload_end - o - 1))
        rt:add(f.cell_class, r[2])
        rt:add(f.cell_count, r[1])
        cells = cells + 1
        points = points + r[1]
      end
    else
      complete = false
    end
    o = payload_end
  else
    o = payload_end  -- a kind this dissector does not know: its records are not looked at
    cells, points = tvb(36, 2):le_uint(), tvb(38, 2):le_uint()
  end
  if flags % 2 == 1 then t:add(f.mac, tvb(payload_end, 8)) end
  local crc_item = t:add_le(f.crc, tvb(len - 4, 4))
  local crc_ok = crc32c(bytes, len - 4) == tvb(len - 4, 4):le_uint()
  local counts_ok = complete and o == payload_end and cells == tvb(36, 2):le_uint() and points == tvb(38, 2):le_uint()
  t:add(f.crc_good, crc_ok)
  t:add(f.counts_good, counts_ok)
  t:add(f.bad, not (crc_ok and counts_ok))
  if not crc_ok then crc_item:add_proto_expert_info(e_crc) end
  if not counts_ok then
    t:add_proto_expert_info(e_counts, string.format("Cell records: %d cells, %d points; header: %d cells, %d points", cells, points,
                                                    tvb(36, 2):le_uint(), tvb(38, 2):le_uint()))
  end
  local what
  if kind == 1 then what = string.format("%u seam vertices", tvb(36, 2):le_uint())
  elseif kind == 2 then what = "heartbeat"
  elseif kind == 3 and len > HEADER + 4 and tvb(HEADER, 1):uint() <= 2 then
    what = string.format("packed cloud, %u points in %u runs", tvb(38, 2):le_uint(), tvb(36, 2):le_uint())
  else what = string.format("%u cells, %u points", tvb(36, 2):le_uint(), tvb(38, 2):le_uint()) end
  pinfo.cols.info = string.format("SSRF seq %u, %s%s%s", tvb(12, 4):le_uint(), what, (flags % 2 == 1) and ", authenticated" or "",
                                  (crc_ok and counts_ok) and "" or " [BAD]")
  return len
end

function ssrf.dissector(tvb, pinfo, tree) return dissect(tvb, pinfo, tree) end

ssrf:register_heuristic("udp", function(tvb, pinfo, tree) return dissect(tvb, pinfo, tree) > 0 end)
