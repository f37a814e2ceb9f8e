<!-- Analytic non-emitting disks (one facing the camera, one turned away by
     flip_normals and lit from behind) and a mesh without vertex normals (an octahedron
     shaded with computed smooth normals) on a floor, under an area light and a point
     light. Used by tests/camera_shapes.rs: pt, bpt and vcm must agree. -->
<scene version="3.0.0">
    <sensor type="perspective">
        <float name="fov" value="45"/>
        <transform name="to_world">
            <lookat origin="0, 1.5, -4" target="0, 0.5, 0" up="0, 1, 0"/>
        </transform>
        <film type="hdrfilm">
            <integer name="width" value="32"/>
            <integer name="height" value="32"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <bsdf type="diffuse" id="white"><rgb name="reflectance" value="0.7"/></bsdf>
    <bsdf type="diffuse" id="red"><rgb name="reflectance" value="0.7, 0.2, 0.1"/></bsdf>
    <bsdf type="diffuse" id="blue"><rgb name="reflectance" value="0.1, 0.2, 0.7"/></bsdf>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="4"/><rotate x="1" angle="-90"/>
        </transform>
        <ref id="white"/>
    </shape>
    <shape type="disk">
        <transform name="to_world">
            <scale value="0.5"/><rotate x="1" angle="200"/><translate x="-0.9" y="0.6" z="0.3"/>
        </transform>
        <ref id="red"/>
    </shape>
    <shape type="disk">
        <boolean name="flip_normals" value="true"/>
        <transform name="to_world">
            <scale value="0.4"/><rotate x="1" angle="-60"/><translate x="1" y="0.45" z="0.5"/>
        </transform>
        <ref id="blue"/>
    </shape>
    <shape type="obj">
        <string name="filename" value="octahedron.obj"/>
        <transform name="to_world">
            <scale value="0.5"/><rotate y="1" angle="30"/><translate y="0.5" z="-0.5"/>
        </transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="0.8"/><rotate x="1" angle="90"/><translate y="3"/>
        </transform>
        <emitter type="area"><rgb name="radiance" value="6"/></emitter>
    </shape>
    <emitter type="point">
        <point name="position" value="2.5, 2, 2"/>
        <rgb name="intensity" value="6"/>
    </emitter>
</scene>
