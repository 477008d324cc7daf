<?xml version="1.0" encoding="UTF-8"?>
<!-- A 3.8 km two-lane freeway with an on-ramp merge: the ramp joins a 300 m acceleration lane
     (edge "merge", three lanes) that ends at merge_end, where the freeway is two lanes again.
     Regenerate the network: netconvert -c merge.netccfg -->
<nodes>
    <node id="start" x="0" y="0"/>
    <node id="merge_start" x="2500" y="0"/>
    <node id="merge_end" x="2800" y="0"/>
    <node id="end" x="3800" y="0"/>
    <node id="ramp_start" x="2200" y="-60"/>
</nodes>
