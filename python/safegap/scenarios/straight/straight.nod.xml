<?xml version="1.0" encoding="UTF-8"?>
<!-- A straight single-lane road of 6 km. Regenerate the network with:
     netconvert -n straight.nod.xml -e straight.edg.xml -o straight.net.xml -->
<nodes>
    <node id="start" x="0.0" y="0.0" type="priority"/>
    <node id="end" x="6000.0" y="0.0" type="priority"/>
</nodes>
