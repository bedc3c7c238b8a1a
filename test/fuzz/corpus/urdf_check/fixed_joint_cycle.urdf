<robot name='arm'><link name='world'/><link name='link1'/><</joint><joint name='j2' type='fixed'><parent link='world'/><child link='world'/><link /></joint></robot>
