<?xml version="1.0" encoding="UTF-8"?>
<!-- Induction loops (E1) on every lane: upstream of the merge (mainline 270 m before it, where its queue shows first; ramp
     near its start) and downstream of the lane drop (700 m after merge_end, where the merged
     traffic has settled). freq: the aggregation interval, s. The output file is relative to
     this file: the bottleneck experiment copies it into each run's folder. -->
<additional>
    <inductionLoop id="up_0" lane="up_0" pos="2200" freq="60" file="merge.e1.xml"/>
    <inductionLoop id="up_1" lane="up_1" pos="2200" freq="60" file="merge.e1.xml"/>
    <inductionLoop id="ramp_0" lane="ramp_0" pos="100" freq="60" file="merge.e1.xml"/>
    <inductionLoop id="down_0" lane="down_0" pos="700" freq="60" file="merge.e1.xml"/>
    <inductionLoop id="down_1" lane="down_1" pos="700" freq="60" file="merge.e1.xml"/>
</additional>
