<Task name="PointAtFinds" priority="0.5" permanent="1" replay="0" description="Three pools (MARY): each object the PTU's search finds, the arm points at">
  <Action filename="WatchForFinds.xml" order="0" wall="0" last="1"/>
</Task>
