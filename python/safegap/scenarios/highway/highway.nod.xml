<?xml version="1.0" encoding="UTF-8"?>
<!-- A highway single-lane road of 10 km. Regenerate the network with:
     netconvert -n highway.nod.xml -e highway.edg.xml -o highway.net.xml -->
<nodes>
    <node id="start" x="0.0" y="0.0" type="priority"/>
    <node id="end" x="10000.0" y="0.0" type="priority"/>
</nodes>
