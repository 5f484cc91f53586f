<ELheader name="Object found" threshold="0.5" exeFilename="object_found" frequency="5" description="a thing the object search found (existence above threshold): point the arm at it">
  <RESPONSE command="addAction" filename="PointArmAt.xml" pool="arm"/>
</ELheader>
