<?xml version="1.0" encoding="UTF-8"?>
<!-- Induction loops (E1) on every lane: upstream of the merge on the two-lane section between
     the entry's narrowing and the merge (300 m before the merge, where its queue shows first;
     a queue here means the merge, not the narrowing, is the binding bottleneck), on the ramp
     near its start, and downstream of the lane drop (500 m after merge_end, where the merged
     traffic has settled). freq: the aggregation interval, s. The output file is relative to
     this file: the bottleneck experiment copies it into each run's folder. -->
<additional>
    <inductionLoop id="up_0" lane="up_0" pos="-300" freq="60" file="merge.e1.xml"/>
    <inductionLoop id="up_1" lane="up_1" pos="-300" freq="60" file="merge.e1.xml"/>
    <inductionLoop id="ramp_0" lane="ramp_0" pos="50" freq="60" file="merge.e1.xml"/>
    <inductionLoop id="down_0" lane="down_0" pos="500" freq="60" file="merge.e1.xml"/>
    <inductionLoop id="down_1" lane="down_1" pos="500" freq="60" file="merge.e1.xml"/>
</additional>
